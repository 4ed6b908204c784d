// The study's internals, shared by study.cpp (runStudy, mergeStudies), study_plan.cpp (the grid
// and one run), study_report.cpp (the outputs) and study_distributed.cpp (a study over MPI ranks).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/log.h"
#include "core/process_group.h"
#include "image/image.h"
#include "integrator/render.h"
#include "study/study.h"

namespace vslcuts::study_detail {

// One cell of the grid, in the order the grid is listed (which fixes the outputs' order).
struct RunSpec {
  std::string name;
  MethodParams mp;
  RenderParams rp;
  bool progressive = false;  // iterations of new light sets for rp.timeBudget (a curve)
  // The plot's series: the method, and each swept option with more than one value ("vsl-cuts
  // stochastic", "vsl-mrcs c300").
  std::string curve;
};
struct Plan {
  std::vector<RunSpec> runs;
  std::vector<std::string> skipped;
};

// The study's grid of runs for a reference of this size (brute-force runs over maxPairs skipped).
Plan planStudy(const StudyParams& p, int width, int height);
// Renders one run (timed from the preparation on, in this process alone) and scores it.
StudyRun executeRun(const StudyParams& p, const Scene& scene, const Image& ref, RunSpec spec, Log& log, Image* color);

// A number as the outputs print it (4 significant digits).
std::string fmt(double v);
// A run's images (EXR, PNG and error map) in OUT/runs/.
void writeRunImages(const StudyParams& p, const StudyRun& run, const Image& color, const Image& ref);
// A run's record in study.json and in the shards' and ranks' messages, and back.
nlohmann::json runToJson(const StudyRun& r);
StudyRun runFromJson(const nlohmann::json& j);
// Curves, plots, the equal-time table, CSV, JSON and the report from the finished runs.
void finishStudy(const StudyParams& p, StudyResult& result, const Image& ref);

// An image in a message between ranks, and back.
void putImage(Packer& out, const Image& img);
Image getImage(Unpacker& in);
// The plan's runs shared out over the ranks of `c` (more than one), one run per rank at a time:
// rank 0 fills `runs` and `have` and writes every run's images and returns true; the other
// ranks return false once the grid is done.
bool runOnRanks(ProcessGroup* c, const StudyParams& p, const Scene& scene, const Image& ref, const Plan& plan,
                std::vector<StudyRun>& runs, std::vector<uint8_t>& have, Log& log);

}  // namespace vslcuts::study_detail
