#include "metrics_http.hpp"

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>

#include "net.hpp"

namespace knotstream::daemon {

namespace asio = boost::asio;
using net::tcp;
using net::use_tuple;

metrics_http::metrics_http(asio::io_context& io, std::function<std::string()> body)
    : io_(io), acceptor_(io), body_(std::move(body)) {}

void metrics_http::start(const std::string& address, std::uint16_t port) {
  net::listen_on(acceptor_, address, port, "listen.metrics_port");
  asio::co_spawn(io_, accept_loop(shared_from_this()), asio::detached);
}

void metrics_http::stop() {
  boost::system::error_code ec;
  acceptor_.close(ec);
}

std::uint16_t metrics_http::port() const {
  boost::system::error_code ec;
  auto ep = acceptor_.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

asio::awaitable<void> metrics_http::accept_loop(std::shared_ptr<metrics_http> self) {
  for (;;) {
    auto [ec, sock] = co_await self->acceptor_.async_accept(use_tuple);
    if (ec) {
      if (ec == asio::error::operation_aborted || !self->acceptor_.is_open()) co_return;
      continue;
    }
    asio::co_spawn(self->io_, serve(self, std::move(sock)), asio::detached);
  }
}

asio::awaitable<void> metrics_http::serve(std::shared_ptr<metrics_http> self, tcp::socket s) {
  asio::steady_timer deadline(self->io_, std::chrono::seconds(5));
  deadline.async_wait([&s](const boost::system::error_code& ec) {
    if (!ec) {
      boost::system::error_code e;
      s.close(e);
    }
  });
  asio::streambuf req(8192);
  auto [ec, n] = co_await asio::async_read_until(s, req, "\r\n\r\n", use_tuple);
  deadline.cancel();
  if (ec) co_return;
  std::string line(asio::buffers_begin(req.data()),
                   asio::buffers_begin(req.data()) + static_cast<std::ptrdiff_t>(std::min<std::size_t>(n, 256)));
  std::string body, status = "200 OK";
  if (line.rfind("GET /metrics", 0) == 0 || line.rfind("GET / ", 0) == 0) {
    body = self->body_();
  } else {
    status = "404 Not Found";
    body = "try /metrics\n";
  }
  std::string resp = "HTTP/1.0 " + status + "\r\nContent-Type: text/plain; version=0.0.4; charset=utf-8\r\nContent-Length: " +
                     std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
  (void)co_await asio::async_write(s, asio::buffer(resp), use_tuple);
  boost::system::error_code e;
  s.shutdown(tcp::socket::shutdown_both, e);
}

}  // namespace knotstream::daemon
