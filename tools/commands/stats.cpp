// `knotstream stats HOST:PORT`: one-shot counters of a running knotstreamd (the protocol's STATS).
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <optional>

#include "command.hpp"
#include "knotstream/client/connection.hpp"

namespace knotstream::tools {
std::pair<std::string, std::uint16_t> parse_endpoint(const std::string& text);  // record.cpp
std::string read_token(const std::string& path);                                // record.cpp
}  // namespace knotstream::tools

namespace {

using namespace knotstream;

struct stats_args {
  std::string endpoint;
  std::string token_file;
  bool json = false;
  double timeout_s = 5;
};

void run_stats(const stats_args& a) {
  const auto [host, port] = tools::parse_endpoint(a.endpoint);
  client::client_options o;
  o.host = host;
  o.port = port;
  o.client_name = "knotstream-stats";
  o.client_role = protocol::role::viewer;
  o.delivery_class = protocol::delivery::live;
  o.reconnect = false;
  if (!a.token_file.empty()) o.token = tools::read_token(a.token_file);
  boost::asio::io_context io;
  std::optional<protocol::stats> got;
  std::string why;
  client::client_handler h;
  std::unique_ptr<client::connection> conn;
  h.on_state = [&](client::connection_state s, const std::string& reason) {
    if (s == client::connection_state::streaming) conn->request_stats();
    if (s == client::connection_state::stopped) {
      why = reason;
      io.stop();
    }
  };
  h.on_record = [&](const protocol::record& r) {
    if (const auto* s = std::get_if<protocol::stats>(&r.body)) {
      got = *s;
      conn->stop();
    }
  };
  conn = std::make_unique<client::connection>(io.get_executor(), o, h);
  boost::asio::steady_timer deadline(io, std::chrono::milliseconds(static_cast<long long>(a.timeout_s * 1000)));
  deadline.async_wait([&](const boost::system::error_code& ec) {
    if (!ec) {
      why = "no STATS within the timeout";
      io.stop();
    }
  });
  conn->start();
  io.run();
  conn->stop();
  conn.reset();
  if (!got) throw tools::command_error(a.endpoint + ": " + (why.empty() ? "no answer" : why));
  if (a.json) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& e : got->entries) j[e.name] = e.value;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  for (const auto& e : got->entries) std::printf("%-22s %.6g\n", e.name.c_str(), e.value);
}

void setup_stats(CLI::App& app) {
  auto args = std::make_shared<stats_args>();
  auto* cmd = app.add_subcommand("stats", "Print the counters of a running knotstreamd once");
  cmd->add_option("endpoint", args->endpoint, "knotstreamd address, HOST:PORT")->required();
  cmd->add_option("--token-file", args->token_file, "pre-shared token (the server's auth.token_file)");
  cmd->add_flag("--json", args->json, "print a JSON object");
  cmd->add_option("--timeout", args->timeout_s, "seconds to wait for the answer");
  cmd->callback([args] { run_stats(*args); });
}

KNOTSTREAM_REGISTER_COMMAND("stats", setup_stats);

}  // namespace
