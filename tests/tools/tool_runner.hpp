#pragma once
/// \file
/// The `knotstream` tool as a black box, for the process-level tests of tests/tools: run it to
/// completion (bounded) with its standard output and error captured, and parse its --json.
/// Header-only.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <string>
#include <vector>

#include "knotstream/test/process.hpp"

namespace knotstream::test::tools {

struct run_result {
  int exit_code = -1;  ///< -1: still running after the limit (then killed)
  std::string out, err;
};

/// Run `tool` with `args` until it exits or `limit` passes (then it is killed), its output in
/// files of `dir`.
inline run_result run_tool(const std::string& tool, const temp_dir& dir, std::vector<std::string> args,
                           std::chrono::milliseconds limit = std::chrono::seconds(60)) {
  static std::atomic<int> n{0};
  const int i = n++;
  const std::string out = dir / ("run-" + std::to_string(i) + ".out"), err = dir / ("run-" + std::to_string(i) + ".err");
  run_result r;
  {
    child_process p(tool, std::move(args), {}, {out, err});
    r.exit_code = p.wait_exit(limit);
  }
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

/// The tool's standard output as JSON; a test failure (and an empty object) when it is not.
inline nlohmann::json parse_json(const run_result& r) {
  try {
    return nlohmann::json::parse(r.out);
  } catch (const nlohmann::json::exception& e) {
    ADD_FAILURE() << "not JSON (" << e.what() << "):\n" << r.out << "\nstderr:\n" << r.err;
    return nlohmann::json::object();
  }
}

}  // namespace knotstream::test::tools
