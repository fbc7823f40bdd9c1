#include "client_session.hpp"

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>

#include <cmath>
#include <csignal>
#include <fstream>
#include <iterator>
#include <variant>

#include "command.hpp"

namespace knotstream::tools {

std::pair<std::string, std::uint16_t> parse_endpoint(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 >= text.size()) {
    throw command_error("'" + text + "' is not HOST:PORT (e.g. 127.0.0.1:7455)", exit_code::usage);
  }
  std::string host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty()) host = "127.0.0.1";
  const std::string digits = text.substr(colon + 1);
  int port = -1;
  if (digits.size() <= 5 && digits.find_first_not_of("0123456789") == std::string::npos) port = std::stoi(digits);
  if (port <= 0 || port > 65535) throw command_error("'" + text + "': the port must be 1-65535", exit_code::usage);
  return {host, static_cast<std::uint16_t>(port)};
}

std::string read_token(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw command_error("cannot read the token file " + path, exit_code::no_input);
  std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  if (t.empty()) throw command_error("the token file " + path + " is empty", exit_code::usage);
  return t;
}

void add_server_options(CLI::App* cmd, server_args& args) {
  cmd->add_option("endpoint", args.endpoint, "knotstreamd address, HOST:PORT")->required();
  cmd->add_option("--token-file", args.token_file, "pre-shared token (the server's auth.token_file)");
  cmd->add_option("--handshake-timeout", args.handshake_timeout_s,
                  "seconds to wait for the server's handshake; a peer that stays silent is not a knotstream server")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

client::client_options make_client_options(const server_args& args, std::string client_name,
                                           protocol::role role, protocol::delivery delivery_class) {
  const auto [host, port] = parse_endpoint(args.endpoint);
  client::client_options o;
  o.host = host;
  o.port = port;
  o.client_name = std::move(client_name);
  o.client_role = role;
  o.delivery_class = delivery_class;
  if (!args.token_file.empty()) o.token = read_token(args.token_file);
  o.handshake_timeout = std::chrono::milliseconds(static_cast<long long>(std::ceil(args.handshake_timeout_s * 1000)));
  return o;
}

// ---------------------------------------------------------------------------------------------

namespace {
// After stop(), how long the connection may take to wind down before run() returns anyway (a
// connect or resolve in progress is not always cancellable at once).
constexpr std::chrono::seconds k_stop_grace{3};
}  // namespace

struct client_session::impl {
  explicit impl(client::client_options o) : options(std::move(o)), give_up(io) {}
  client::client_options options;
  boost::asio::io_context io;
  boost::asio::steady_timer give_up;
  std::unique_ptr<client::connection> conn;
  session_outcome outcome;
};

client_session::client_session(client::client_options options)
    : impl_(std::make_unique<impl>(std::move(options))) {}

client_session::~client_session() = default;

void client_session::stop() {
  auto& s = *impl_;
  if (!s.conn || s.outcome.requested) return;
  s.outcome.requested = true;
  s.conn->stop();
  s.give_up.expires_after(k_stop_grace);
  s.give_up.async_wait([&s](const boost::system::error_code& ec) {
    if (!ec) s.io.stop();
  });
}

void client_session::request_stats() {
  if (impl_->conn) impl_->conn->request_stats();
}

std::uint64_t client_session::bytes_received() const { return impl_->conn ? impl_->conn->counters().bytes_in : 0; }

session_outcome client_session::run(client::client_handler handler, std::chrono::milliseconds period,
                                    tick_function on_tick) {
  auto& s = *impl_;
  s.outcome = {};
  client::client_handler h;
  h.on_welcome = [&s, on_welcome = std::move(handler.on_welcome)](const protocol::welcome& w) {
    s.outcome.connected = true;
    if (on_welcome) on_welcome(w);
  };
  h.on_record = [&s, on_record = std::move(handler.on_record)](const protocol::record& r) {
    if (std::holds_alternative<protocol::end>(r.body)) s.outcome.end_received = true;
    if (on_record) on_record(r);
  };
  h.on_state = [&s, on_state = std::move(handler.on_state)](client::connection_state state, const std::string& why) {
    if (on_state) on_state(state, why);
    if (state == client::connection_state::waiting || state == client::connection_state::stopped) {
      if (!why.empty() && why != "stopped") s.outcome.last_problem = why;
    }
    if (state == client::connection_state::stopped) {
      s.outcome.reason = why;
      s.io.stop();
    }
  };
  s.conn = std::make_unique<client::connection>(s.io.get_executor(), s.options, std::move(h));

  boost::asio::signal_set signals(s.io, SIGINT, SIGTERM);
  signals.async_wait([this, &s](const boost::system::error_code& ec, int signal) {
    if (ec) return;
    s.outcome.interrupted = true;
    s.outcome.signal = signal;
    stop();
  });
  boost::asio::steady_timer tick(s.io);
  const auto t0 = std::chrono::steady_clock::now();
  std::function<void(const boost::system::error_code&)> on_timer = [&](const boost::system::error_code& ec) {
    if (ec || s.outcome.requested) return;
    if (!on_tick(std::chrono::steady_clock::now() - t0)) {
      stop();
      return;
    }
    tick.expires_after(period);
    tick.async_wait(on_timer);
  };
  if (on_tick) {
    tick.expires_after(period);
    tick.async_wait(on_timer);
  }
  s.conn->start();
  s.io.run();
  s.conn->stop();
  s.conn.reset();
  return s.outcome;
}

// ---------------------------------------------------------------------------------------------

bool server_counters::update(const protocol::record& r) {
  const auto* s = std::get_if<protocol::stats>(&r.body);
  if (s == nullptr) return false;
  for (const auto& e : s->entries) values_[e.name] = e.value;
  return true;
}

double server_counters::get(const std::string& name) const {
  const auto it = values_.find(name);
  return it == values_.end() ? 0.0 : it->second;
}

double rate_meter::per_second(std::uint64_t total, std::chrono::steady_clock::time_point now) {
  const double dt = std::chrono::duration<double>(now - last_time_).count();
  const double rate = dt > 0 && total >= last_total_ ? double(total - last_total_) / dt : 0.0;
  last_total_ = total;
  last_time_ = now;
  return rate;
}

}  // namespace knotstream::tools
