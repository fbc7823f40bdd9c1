#pragma once
/// \file
/// The exit status of every knotstream program (`knotstream` and its sub-commands, `knotstreamd`,
/// `knotstream-sim`): one table, rendered in `--help` and listed in docs/operations.md, so a
/// script can tell a typo from a missing file from a damaged recording the same way everywhere.

#include <array>
#include <string>
#include <string_view>

namespace knotstream {

/// A process exit status. The values are an interface (scripts and systemd units test them):
/// never renumber one; add new ones at the end.
enum class exit_code : int {
  ok = 0,               ///< done
  failure = 1,          ///< anything not listed below (an output that cannot be written, a start-up failure)
  usage = 2,            ///< bad command line or configuration: unknown option, bad value, a length without a unit
  out_of_bound = 3,     ///< a check failed: decoded samples outside the error bound, a conversion not the same samples
  damaged_input = 4,    ///< the input is corrupt, cut short, not whole, or not what its format says
  no_input = 5,         ///< an input file (or the config file) does not exist or cannot be opened
  peer_failure = 6,     ///< the server refused us, went away, or is not a knotstream server
};

/// One row of the table: the status, its name and what it means, for help texts and the docs.
struct exit_code_entry {
  exit_code code;
  std::string_view name;
  std::string_view meaning;
};

/// Every exit status, in numeric order.
inline constexpr std::array<exit_code_entry, 7> k_exit_codes{{
    {exit_code::ok, "ok", "success"},
    {exit_code::failure, "failure", "any other failure: an output that cannot be written, a daemon that cannot start"},
    {exit_code::usage, "usage", "bad command line or configuration (unknown option, bad value, a length or duration without its unit)"},
    {exit_code::out_of_bound, "out_of_bound", "a check failed: decoded samples outside the error bound, a conversion that changed the samples"},
    {exit_code::damaged_input, "damaged_input", "the input is corrupt, cut short, not whole, or not a valid file of its format"},
    {exit_code::no_input, "no_input", "an input file (or the config file) does not exist or cannot be opened"},
    {exit_code::peer_failure, "peer_failure", "the server refused the connection or the session, or is not a knotstream server"},
}};

/// The value to return from `main`.
constexpr int to_int(exit_code c) noexcept { return static_cast<int>(c); }

/// "Exit status: 0 success; 1 ...": the table as one paragraph, for a `--help` footer.
inline std::string exit_codes_help() {
  std::string s = "Exit status:";
  for (const auto& e : k_exit_codes) {
    s += ' ';
    s += std::to_string(to_int(e.code));
    s += ' ';
    s += e.meaning;
    s += ';';
  }
  s.back() = '.';
  s += " (docs/operations.md, \"Exit status\")";
  return s;
}

}  // namespace knotstream
