// The vslcuts command `study`: a grid of runs against a reference, one shard of it, or the shards merged.
#include <cmath>
#include <cstdio>

#include "cli.h"
#include "core/error.h"

namespace vslcuts::cli {

int runStudyCommand(StudyCommand& c) {
  StudyParams& sp = c.params;
  Log log;
  log.quiet = sp.quiet || !lead();
  log.silent = !lead();
  if (!c.mergeDirs.empty()) {
    if (!c.shard.empty()) throw InputError("--merge", "merges shards; it runs none itself (drop --shard)");
    if (gProcesses && !lead()) return 0;
    StudyResult r = mergeStudies(sp, c.mergeDirs, log);
    std::fprintf(stderr, "vslcuts: %zu runs merged into %s\n", r.runs.size(), sp.outDir.c_str());
    return 0;
  }
  if (sp.scene.empty()) throw InputError("study", "needs a scene (or --merge DIR...)");
  if (sp.reference.empty()) throw InputError("study", "needs --reference EXR");
  sp.processes = gProcesses;
  StudyResult r = runStudy(sp, log);
  gSettled = true;
  if (!lead()) return 0;
  if (sp.shards > 0) {
    std::fprintf(stderr, "vslcuts: shard %d/%d: %zu runs written to %s\n", sp.shard, sp.shards, r.runs.size(),
                 sp.outDir.c_str());
    return 0;
  }
  std::fprintf(
      stderr, "vslcuts: study of %zu runs written to %s (study.csv, study.json, relmse_vs_time.svg/.png, index.html)\n",
      r.runs.size(), sp.outDir.c_str());
  for (const auto& [t, m] : r.bestAtTime) std::fprintf(stderr, "  at %8.3g s lowest relMSE: %s\n", t, m.c_str());
  for (const StudyRun& run : r.runs)
    if (std::isfinite(run.ptSecondsAtEqualError))
      std::fprintf(stderr, "  %s: relMSE %.4g in %.3g s; the path tracer needs %.4g s for it%s: %.3gx\n",
                   run.name.c_str(), run.metrics.relMse, run.seconds, run.ptSecondsAtEqualError,
                   run.ptExtrapolated ? " (1/t extrapolated)" : "", run.speedupVsPt());
  return 0;
}

}  // namespace vslcuts::cli
