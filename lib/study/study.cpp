// The study's runs: runStudy (the reference, the grid in this process, over MPI ranks or as one
// shard) and mergeStudies (the shards of a grid into one study).
#include "study/study.h"

#include <dirent.h>
#include <sys/stat.h>

#include <fstream>
#include <map>

#include "core/error.h"
#include "integrator/methods.h"
#include "integrator/path_tracer.h"
#include "integrator/render.h"
#include "scene/builtin.h"
#include "study/study_internal.h"

namespace vslcuts {

using namespace study_detail;

namespace {

void makeDir(const std::string& d) {
  if (mkdir(d.c_str(), 0755) != 0 && errno != EEXIST) throw InputError(d, "cannot create the folder");
}

bool exists(const std::string& p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0;
}

// The same folder under any spelling (out, out/, ./out, a symlink): device and inode.
bool sameFolder(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

std::string shardFile(const std::string& dir, int k, int n) {
  return dir + "/shard-" + std::to_string(k) + "-of-" + std::to_string(n) + ".json";
}

}  // namespace

StudyResult runStudy(const StudyParams& p, Log& log) {
  ProcessGroup* c = p.processes && p.processes->size() > 1 ? p.processes : nullptr;
  const bool lead = !c || c->rank() == 0;
  if (c && p.shards > 0)
    throw InputError("--shard", "is for job arrays without MPI; under mpirun the ranks share the grid");
  if (p.shards > 0 && (p.shard < 1 || p.shard > p.shards))
    throw InputError("--shard",
                     std::to_string(p.shard) + "/" + std::to_string(p.shards) + " is not K/N with 1 <= K <= N");
  for (const std::string& m : p.methods) methodInfo(m);  // an unknown name fails before any run
  std::unique_ptr<Scene> scene;
  Image ref;
  // Rank 0 makes the folders and reads (or renders) the reference; every rank loads the scene.
  bool makeRef = false;
  onEveryRank(c, [&] {
    if (lead) {
      makeDir(p.outDir);
      makeDir(p.outDir + "/runs");
      if (!exists(p.reference)) {
        if (p.shards > 0)
          throw InputError(p.reference,
                           "does not exist: make the reference once before the shards (a study without "
                           "--shard, or vslcuts render --method pt), so that every shard scores against it");
        if (!(p.makeReference > 0))
          throw InputError(p.reference,
                           "does not exist (render one with --method pt --time, or pass --make-reference SECONDS)");
        makeRef = true;
      }
    }
    scene = loadSceneArg(p.scene, log, p.load);
  });
  if (c) makeRef = c->broadcast(makeRef ? "1" : "0", 0) == "1";
  if (makeRef) {
    log.info("study: rendering the reference for " + fmt(p.makeReference) + " s");
    RenderParams rp;
    rp.width = p.width, rp.height = p.height, rp.timeBudget = p.makeReference, rp.seed = p.seed + 1000003,
    rp.threads = p.threads, rp.quiet = p.quiet, rp.processes = c;  // every rank renders a share
    RenderOutput out = render(*scene, PathTracer(p.path), rp);
    if (lead)
      writeExr(p.reference, {{"", {"R", "G", "B"}, &out.color}},
               {{"vslcuts/params", "reference pt " + fmt(p.makeReference) + " s"}});
  }
  onEveryRank(c, [&] {
    if (lead) {
      ref = readExr(p.reference);
      if (size_t n = countNonFinite(ref))
        throw InputError(p.reference, std::to_string(n) + " NaN/Inf pixels in the reference");
    }
  });
  if (c) {  // the reference travels with the job: the other ranks need not see its file
    Packer mine;
    if (lead) putImage(mine, ref);
    std::string bytes = c->broadcast(mine.bytes, 0);
    Unpacker in(bytes);
    if (!lead) ref = getImage(in);
  }

  Plan plan = planStudy(p, ref.width, ref.height);
  StudyResult result;
  result.skipped = plan.skipped;
  std::vector<StudyRun> runs(plan.runs.size());
  std::vector<uint8_t> have(plan.runs.size(), 0);  // not vector<bool>: two threads write it
  if (!c) {
    for (size_t i = 0; i < plan.runs.size(); ++i) {
      if (p.shards > 0 && int(i % size_t(p.shards)) != p.shard - 1) continue;
      Image color;
      runs[i] = executeRun(p, *scene, ref, plan.runs[i], log, &color);
      have[i] = true;
      writeRunImages(p, runs[i], color, ref);
    }
  } else if (!runOnRanks(c, p, *scene, ref, plan, runs, have, log)) {
    return result;  // rank 0 writes everything
  }
  for (size_t i = 0; i < runs.size(); ++i)
    if (have[i]) result.runs.push_back(runs[i]);
  if (p.shards > 0) {
    // A shard writes its runs (with their grid index) for `--merge`, not the study's summary.
    nlohmann::json js = {{"scene", p.scene},
                         {"reference", p.reference},
                         {"shard", p.shard},
                         {"shards", p.shards},
                         {"grid", plan.runs.size()},
                         {"skipped", plan.skipped},
                         {"runs", nlohmann::json::array()},
                         {"reference_size", {ref.width, ref.height}},
                         {"reference_mean", ref.meanLuminance()}};
    for (size_t i = 0; i < runs.size(); ++i)
      if (have[i]) {
        nlohmann::json r = runToJson(runs[i]);
        r["index"] = i;
        js["runs"].push_back(r);
      }
    std::ofstream f(shardFile(p.outDir, p.shard, p.shards));
    if (!(f << js.dump(2) << "\n")) throw InputError(shardFile(p.outDir, p.shard, p.shards), "cannot write");
    return result;
  }
  finishStudy(p, result, ref);
  return result;
}

StudyResult mergeStudies(const StudyParams& p, const std::vector<std::string>& dirs, Log& log) {
  if (dirs.empty()) throw InputError("--merge", "needs the folders of the shards");
  makeDir(p.outDir);
  makeDir(p.outDir + "/runs");
  std::map<int, nlohmann::json> shards;
  std::map<int, std::string> shardDir;
  int total = 0;
  size_t grid = 0;
  nlohmann::json first;
  for (const std::string& d : dirs) {
    DIR* dir = opendir(d.c_str());
    if (!dir) throw InputError(d, "cannot open the folder");
    std::vector<std::string> files;
    while (dirent* e = readdir(dir)) {
      std::string n = e->d_name;
      if (n.rfind("shard-", 0) == 0 && n.size() > 5 && n.substr(n.size() - 5) == ".json") files.push_back(n);
    }
    closedir(dir);
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) {
      std::string path = d + "/" + f;
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(std::ifstream(path));
        int k = j.at("shard").get<int>(), n = j.at("shards").get<int>();
        if (first.is_null()) {
          first = j;
          total = n;
          grid = j.at("grid").get<size_t>();
        }
        if (n != total || j.at("grid").get<size_t>() != grid || j.at("scene") != first.at("scene"))
          throw InputError(path,
                           "belongs to another study (scene, grid or shard count differ from " + dirs.front() + ")");
        if (shards.count(k)) throw InputError(path, "shard " + std::to_string(k) + " is also in " + shardDir[k]);
        shards[k] = j;
        shardDir[k] = d;
      } catch (const nlohmann::json::exception& e) {
        throw InputError(path, std::string("not a study shard: ") + e.what());
      }
    }
  }
  if (shards.empty())
    throw InputError(dirs.front(), "holds no shard-K-of-N.json (run `vslcuts study --shard K/N` first)");
  std::string missing;
  for (int k = 1; k <= total; ++k)
    if (!shards.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
  if (!missing.empty()) throw InputError(dirs.front(), "shards missing: " + missing + " of " + std::to_string(total));
  std::vector<StudyRun> runs(grid);
  std::vector<bool> have(grid, false);
  StudyResult result;
  for (const auto& [k, j] : shards) {
    if (k == 1) result.skipped = j.at("skipped").get<std::vector<std::string>>();
    for (const auto& r : j.at("runs")) {
      size_t i = r.at("index").get<size_t>();
      if (i >= grid || have[i])
        throw InputError(shardDir[k], "shard " + std::to_string(k) + " has a run twice or out of the grid");
      runs[i] = runFromJson(r);
      have[i] = true;
      // The images stay where their shard wrote them unless the merge goes elsewhere.
      if (!sameFolder(shardDir[k], p.outDir))
        for (const char* ext : {".exr", ".png", "_error.png"}) {
          std::string from = shardDir[k] + "/runs/" + runs[i].name + ext, to = p.outDir + "/runs/" + runs[i].name + ext;
          std::ifstream src(from, std::ios::binary);
          if (!src) throw InputError(from, "is missing (shard " + std::to_string(k) + ")");
          std::ofstream dst(to, std::ios::binary);
          if (!(dst << src.rdbuf())) throw InputError(to, "cannot write");
        }
    }
  }
  for (size_t i = 0; i < grid; ++i) {
    if (!have[i]) throw InputError(dirs.front(), "the shards lack run " + std::to_string(i) + " of the grid");
    result.runs.push_back(runs[i]);
  }
  StudyParams q = p;
  q.scene = first.at("scene").get<std::string>();
  if (q.reference.empty()) q.reference = first.at("reference").get<std::string>();
  Image ref = readExr(q.reference);
  // Every shard was scored against this reference (its size and mean luminance, exactly).
  for (const auto& [k, j] : shards)
    if (j.value("reference_mean", -1.0) != ref.meanLuminance() ||
        j.value("reference_size", nlohmann::json()) != nlohmann::json{ref.width, ref.height})
      throw InputError(q.reference,
                       "is not the reference shard " + std::to_string(k) + " was scored against (" + shardDir[k] + ")");
  finishStudy(q, result, ref);
  log.info("study: merged " + std::to_string(total) + " shards, " + std::to_string(grid) + " runs");
  return result;
}

}  // namespace vslcuts
