// The study over MPI ranks: runs handed out one at a time to whichever rank is free, and the
// messages that carry them.
#include <atomic>
#include <thread>

#include "core/error.h"
#include "study/study_internal.h"

namespace vslcuts::study_detail {

namespace {

// Messages of a distributed study: a rank's finished run (its index, JSON and image; index -1 in
// its first request) and rank 0's answer (the next run's index, -1 for the end).
enum : int { kTagStudyDone = 7201, kTagStudyNext = 7202 };

void putString(Packer& out, const std::string& s) {
  out.put(uint64_t(s.size()));
  out.putBytes(s.data(), s.size());
}
std::string getString(Unpacker& in) {
  uint64_t n = in.get<uint64_t>();
  if (n > (uint64_t(1) << 31)) throw Error("malformed string message");
  std::string s(size_t(n), '\0');
  in.getBytes(&s[0], size_t(n));
  return s;
}

}  // namespace

void putImage(Packer& out, const Image& img) {
  out.put(int32_t(img.width)), out.put(int32_t(img.height)), out.put(int32_t(img.channels));
  out.putBytes(img.data.data(), img.data.size() * sizeof(float));
}
Image getImage(Unpacker& in) {
  int w = in.get<int32_t>(), h = in.get<int32_t>(), c = in.get<int32_t>();
  if (w < 0 || h < 0 || c < 1 || c > 4 || size_t(w) * size_t(h) > (size_t(1) << 30))
    throw Error("malformed image message");
  Image img(w, h, c);
  in.getBytes(img.data.data(), img.data.size() * sizeof(float));
  return img;
}

bool runOnRanks(ProcessGroup* c, const StudyParams& p, const Scene& scene, const Image& ref, const Plan& plan,
                std::vector<StudyRun>& runs, std::vector<uint8_t>& have, Log& log) {
  const bool lead = c->rank() == 0;
  // One run per rank at a time, each timed on its own rank. Rank 0 runs its share on the main
  // thread; a serving thread hands the next index to whichever rank finishes, and keeps the
  // runs that come back (their images are written after rank 0's last run, outside any timing).
  std::atomic<size_t> next{0};
  std::vector<Image> images(plan.runs.size());
  if (lead) {
    std::string failure;
    std::thread server([&] {
      try {
        Backoff backoff;
        for (int ended = 0; ended < c->size() - 1;) {
          int src = c->probe(kTagStudyDone);
          if (src < 0) {
            backoff.pause();
            continue;
          }
          backoff.reset();
          std::string msg = c->recv(src, kTagStudyDone, "a rank's study run");
          Unpacker in(msg);
          int64_t idx = in.get<int64_t>();
          if (idx >= int64_t(plan.runs.size())) throw Error("malformed study message from rank " + std::to_string(src));
          if (idx >= 0) {
            runs[size_t(idx)] = runFromJson(nlohmann::json::parse(getString(in)));
            images[size_t(idx)] = getImage(in);
            have[size_t(idx)] = true;
          }
          size_t n = next.fetch_add(1);
          Packer answer;
          answer.put(int64_t(n < plan.runs.size() ? int64_t(n) : -1));
          if (n >= plan.runs.size()) ++ended;
          c->send(src, kTagStudyNext, answer.bytes);
        }
      } catch (const std::exception& e) {
        failure = e.what();
      }
    });
    try {
      for (size_t i; (i = next.fetch_add(1)) < plan.runs.size();) {
        runs[i] = executeRun(p, scene, ref, plan.runs[i], log, &images[i]);
        have[i] = true;
      }
    } catch (const std::exception& e) {
      c->abort("study: " + std::string(e.what()), 1);  // the serving thread would wait for ever
    }
    server.join();
    if (!failure.empty()) c->abort("distributed study: " + failure, 1);
    for (size_t i = 0; i < plan.runs.size(); ++i) writeRunImages(p, runs[i], images[i], ref);
  } else {
    Log quietLog;
    quietLog.quiet = quietLog.silent = true;
    StudyParams quietParams = p;  // no progress bars but rank 0's
    quietParams.quiet = true;
    Packer first;
    first.put(int64_t(-1));
    c->send(0, kTagStudyDone, first.bytes);
    for (;;) {
      std::string msg = c->recv(0, kTagStudyNext, "the next study run from rank 0");
      Unpacker in(msg);
      int64_t idx = in.get<int64_t>();
      if (idx < 0) break;
      Image color;
      StudyRun run = executeRun(quietParams, scene, ref, plan.runs[size_t(idx)], quietLog, &color);
      Packer done;
      done.put(idx);
      putString(done, runToJson(run).dump());
      putImage(done, color);
      c->send(0, kTagStudyDone, done.bytes);
    }
    return false;  // rank 0 writes everything
  }
  return true;
}

}  // namespace vslcuts::study_detail
