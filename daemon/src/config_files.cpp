#include "knotstream/daemon/config_files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "knotstream/daemon/auth.hpp"

namespace knotstream::daemon {

namespace {

namespace fs = std::filesystem;

std::string why(int err) { return std::string(" (") + std::strerror(err) + ")"; }

// A file the daemon reads: there, a regular file, and opens for reading as this user.
bool check_readable(std::string_view key, const fs::path& p, std::vector<config_file_problem>& out) {
  std::error_code ec;
  const auto st = fs::status(p, ec);
  if (!fs::exists(st)) {
    out.push_back({std::string(key) + ": " + p.string() + ": no such file", exit_code::no_input});
    return false;
  }
  if (!fs::is_regular_file(st)) {
    out.push_back({std::string(key) + ": " + p.string() + ": not a regular file", exit_code::no_input});
    return false;
  }
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    out.push_back({std::string(key) + ": " + p.string() + ": cannot be read" + why(errno), exit_code::no_input});
    return false;
  }
  ::close(fd);
  return true;
}

// A directory the daemon writes into, creating it (and its parents) when missing: it, or the
// nearest ancestor that exists, is a directory this user may create entries in.
void check_writable_dir(std::string_view key, const fs::path& dir, std::string_view what,
                        std::vector<config_file_problem>& out) {
  fs::path p = fs::absolute(dir);
  std::error_code ec;
  while (!fs::exists(fs::symlink_status(p, ec)) && p.has_parent_path() && p.parent_path() != p) p = p.parent_path();
  const std::string head = std::string(key) + ": " + std::string(what);
  if (!fs::is_directory(p, ec)) {
    out.push_back({head + ": " + p.string() + " is not a directory", exit_code::usage});
  } else if (::access(p.c_str(), W_OK | X_OK) != 0) {
    out.push_back({head + ": " + p.string() + " is not writable" + why(errno), exit_code::usage});
  }
}

}  // namespace

std::vector<config_file_problem> check_config_files(const config& c) {
  std::vector<config_file_problem> out;
  if (c.source.kind == source_kind::replay) check_readable("source.path", c.source.replay_path, out);
  if (!c.auth.token_file.empty() && check_readable("auth.token_file", c.auth.token_file, out)) {
    try {
      (void)read_token_file(c.auth.token_file);
    } catch (const std::exception&) {  // readable a moment ago: the one reason left is no token in it
      out.push_back({"auth.token_file: " + c.auth.token_file.string() + " is empty (the token is its bytes without a final newline)",
                     exit_code::usage});
    }
  }
  if (!c.spool.directory.empty()) check_writable_dir("spool.directory", c.spool.directory, "the spool", out);
  if (!c.log.file.empty()) {
    std::error_code ec;
    const auto st = fs::status(c.log.file, ec);
    if (fs::exists(st)) {
      if (fs::is_directory(st)) {
        out.push_back({"log.file: " + c.log.file.string() + " is a directory", exit_code::usage});
      } else if (::access(c.log.file.c_str(), W_OK) != 0) {
        out.push_back({"log.file: " + c.log.file.string() + " is not writable" + why(errno), exit_code::usage});
      }
    } else {
      check_writable_dir("log.file", fs::absolute(c.log.file).parent_path(), "the log's directory", out);
    }
  }
  return out;
}

}  // namespace knotstream::daemon
