// The vslcuts command: `render`, `compare`, `study` and `info`. Every failure ends in one line on
// stderr and a non-zero exit.
#include <csignal>
#include <cstdio>
#include <string>

#include "cli.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "integrator/memory.h"

using namespace vslcuts;
using namespace vslcuts::cli;

namespace vslcuts::cli {
ProcessGroup* gProcesses = nullptr;
bool gSettled = false;
}  // namespace vslcuts::cli

extern "C" void onInterrupt(int sig) {
  requestInterrupt();
  std::signal(sig, SIG_DFL);  // a second Ctrl-C stops at once
}

int runMain(int argc, char** argv);

int main(int argc, char** argv) {
  interruptFlag();  // the flag exists before the handler can touch it (a static initialised in a handler is not
                    // signal-safe)
  std::signal(SIGINT, onInterrupt);
  gProcesses = startProcessGroup(&argc, &argv);
  // mpirun passes Ctrl-C on to the ranks as SIGTERM: the same as Ctrl-C.
  if (gProcesses) std::signal(SIGTERM, onInterrupt);
  int code = runMain(argc, argv);
  finalizeProcessGroup();
  return code;
}

int runMain(int argc, char** argv) {
  CLI::App app{"vslcuts: many-light renderer for glossy global illumination (virtual spherical lights, lightcuts)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "vslcuts 0.1.0");
  double mpiTimeout = 600;
  RenderCommand rc;
  CLI::App* render = addRenderCommand(app, rc, mpiTimeout);
  CompareArgs ca;
  CLI::App* compare = addCompareCommand(app, ca);
  StudyCommand sc;
  CLI::App* study = addStudyCommand(app, sc, mpiTimeout);
  InfoArgs ia;
  CLI::App* info = addInfoCommand(app, ia);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (!lead()) return e.get_exit_code();  // every rank parses alike: rank 0 alone says so
    return app.exit(e);
  }
  if (gProcesses) gProcesses->timeoutSeconds = mpiTimeout;
  try {
    if (*render) {
      resolveRenderCommand(render, rc);
      return runRender(rc.args);
    }
    if (gProcesses && !lead() && (*info || *compare)) return 0;  // one answer, from rank 0
    if (*info) return runInfo(ia);
    if (*compare) return runCompare(ca);
    if (*study) {
      resolveStudyCommand(study, sc);
      return runStudyCommand(sc);
    }
  } catch (const AgreedError& e) {
    if (lead()) std::fprintf(stderr, "vslcuts: error: %s\n", e.what());
    return 1;
  } catch (const Interrupted& e) {
    if (gProcesses && !gSettled) gProcesses->abort(std::string(e.what()) + "; nothing was written", 130);
    std::fprintf(stderr, "vslcuts: %s; nothing was written\n", e.what());
    return 130;
  } catch (const std::bad_alloc&) {
    std::string source;
    std::string msg = "out of memory: the run needs more than the " + formatBytes(double(availableMemory(&source))) +
                      " this process may use (" + source + "); use fewer --lights or a smaller image";
    if (gProcesses && !gSettled) gProcesses->abort(msg, 1);
    std::fprintf(stderr, "vslcuts: error: %s\n", msg.c_str());
    return 1;
  } catch (const std::exception& e) {
    if (gProcesses && !gSettled) gProcesses->abort(e.what(), 1);
    std::fprintf(stderr, "vslcuts: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
