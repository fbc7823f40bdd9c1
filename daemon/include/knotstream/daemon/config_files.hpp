#pragma once
/// \file
/// The files and directories a configuration names, checked as knotstreamd will use them, before
/// it starts (and by `knotstreamd --check-config`): the replay recording, the token file, the
/// spool directory and the log file. The shell's side of configuration: it looks at the file
/// system, and changes nothing on it (a spool directory or log directory that does not exist yet
/// is fine when the daemon can create it).

#include <string>
#include <vector>

#include "knotstream/core/exit_code.hpp"
#include "knotstream/daemon/config.hpp"

namespace knotstream::daemon {

/// One file the daemon could not use: the key that names it and why, e.g.
/// "auth.token_file: /etc/knotstream/token: cannot be read (No such file or directory)".
struct config_file_problem {
  std::string message;  ///< starts with the key
  exit_code code;       ///< no_input: missing or unreadable; usage: there but not usable (empty, not a directory, not writable)
};

/// Every problem with the files `c` names, in the order of the keys (empty: all usable).
[[nodiscard]] std::vector<config_file_problem> check_config_files(const config& c);

}  // namespace knotstream::daemon
