#pragma once
// metrics_http: the Prometheus endpoint, a minimal HTTP/1.0 responder: a bounded request, one
// response (GET /metrics or GET /: the text; anything else: 404), close.
#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace knotstream::daemon {

class metrics_http : public std::enable_shared_from_this<metrics_http> {
 public:
  /// `body`: the metrics text, made per request on the io_context.
  metrics_http(boost::asio::io_context& io, std::function<std::string()> body);

  /// Listen on address:port (0: any free port) and serve. Throws std::runtime_error naming
  /// listen.metrics_port when it cannot bind.
  void start(const std::string& address, std::uint16_t port);
  void stop();
  /// The bound port; 0 when not listening.
  [[nodiscard]] std::uint16_t port() const;

 private:
  static boost::asio::awaitable<void> accept_loop(std::shared_ptr<metrics_http> self);
  static boost::asio::awaitable<void> serve(std::shared_ptr<metrics_http> self, boost::asio::ip::tcp::socket s);

  boost::asio::io_context& io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::function<std::string()> body_;
};

}  // namespace knotstream::daemon
