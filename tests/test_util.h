// Helpers shared by the tests: temporary files, running the CLI, statistics.
#pragma once

#include <memory>
#include <string>

#include "scene/scene.h"

namespace vslcuts::test {

std::string tempPath(const std::string& name);
// A scene from tests/data, loaded quietly.
std::unique_ptr<Scene> loadTestScene(const std::string& name);
void writeFile(const std::string& path, const std::string& content);
std::string readFile(const std::string& path);
struct RunResult {
  int exitCode = -1;
  std::string output;  // stdout + stderr
};
// Runs the vslcuts binary with the given argument string (shell-quoted by the caller) under
// `timeout -s KILL`, so a hang shows up as a signal (exit code >= 128) instead of blocking.
RunResult runCli(const std::string& args, int timeoutSeconds = 60);
// Runs a shell command the same way (stdout + stderr, killed after timeoutSeconds).
RunResult runShell(const std::string& command, int timeoutSeconds = 60);
std::string base64(const std::string& bytes);
// Upper tail probability of the chi-square distribution with k degrees of freedom.
double chiSquareSurvival(double x, double k);
// Two-sided normal quantile for a tail probability p (e.g. p = 1e-3 -> 3.29).
double normalQuantileTwoSided(double p);

}  // namespace vslcuts::test
