// `knotstream stats HOST:PORT`: one-shot counters of a running knotstreamd (the protocol's STATS).
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <optional>

#include "client_session.hpp"
#include "command.hpp"

namespace {

using namespace knotstream;

struct stats_args {
  tools::server_args server;
  bool json = false;
  double timeout_s = 5;
};

void run_stats(const stats_args& a) {
  auto o = tools::make_client_options(a.server, "knotstream-stats", protocol::role::viewer, protocol::delivery::live);
  o.reconnect = false;
  o.subscribe = false;  // counters only: no session records (an ended session would send its END)
  tools::client_session session(o);
  std::optional<protocol::stats> got;
  bool timed_out = false;
  client::client_handler h;
  h.on_state = [&](client::connection_state s, const std::string&) {
    if (s == client::connection_state::streaming) session.request_stats();
  };
  h.on_record = [&](const protocol::record& r) {
    if (const auto* s = std::get_if<protocol::stats>(&r.body)) {
      got = *s;
      session.stop();
    }
  };
  const auto timeout = std::chrono::milliseconds(static_cast<long long>(a.timeout_s * 1000));
  const auto outcome = session.run(std::move(h), timeout, [&](std::chrono::steady_clock::duration) {
    timed_out = true;
    return false;
  });
  if (!got) {
    const std::string why = timed_out ? "no STATS within " + std::to_string(timeout.count()) + " ms"
                                      : (outcome.reason.empty() ? std::string("no answer") : outcome.reason);
    throw tools::command_error(a.server.endpoint + ": " + why, exit_code::peer_failure);
  }
  if (a.json) {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& e : got->entries) j[e.name] = e.value;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  for (const auto& e : got->entries) std::printf("%-22s %.6g\n", e.name.c_str(), e.value);
}

void setup_stats(CLI::App& app) {
  auto args = std::make_shared<stats_args>();
  auto* cmd = app.add_subcommand("stats", "Print the counters of a running knotstreamd once");
  tools::add_server_options(cmd, args->server);
  cmd->add_flag("--json", args->json, "print a JSON object");
  cmd->add_option("--timeout", args->timeout_s, "seconds to wait for the answer")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->callback([args] { run_stats(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("stats", setup_stats);

}  // namespace
