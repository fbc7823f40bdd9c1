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

using knotstream::test::run_result;

/// Run `tool` with `args` to completion (bounded), its output captured (test::run_to_exit).
inline run_result run_tool(const std::string& tool, const temp_dir& dir, std::vector<std::string> args,
                           std::chrono::milliseconds limit = std::chrono::seconds(60)) {
  return run_to_exit(tool, dir, std::move(args), limit);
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
