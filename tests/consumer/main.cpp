// Uses each installed library once: a record is encoded and decoded (protocol), a client
// connection object is created (client, Asio) and a proof computed (client, OpenSSL).
#include <boost/asio/io_context.hpp>
#include <cstdio>
#include <vector>

#include "knotstream/client/auth.hpp"
#include "knotstream/client/connection.hpp"
#include "knotstream/core/result.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"

int main() {
  namespace proto = knotstream::protocol;
  std::vector<std::uint8_t> bytes;
  proto::encode_preamble(bytes);
  if (!proto::encode(proto::ping{42, 1}, bytes).ok()) return 1;
  proto::record_decoder decoder;
  std::vector<proto::record> records;
  (void)decoder.feed(bytes, records);
  if (records.size() != 1 || std::get<proto::ping>(records[0].body).id != 42) return 2;

  boost::asio::io_context ioc;
  knotstream::client::connection c(ioc.get_executor(), {}, {});
  const auto proof = knotstream::client::client_proof("token", {}, {}, {}, proto::role::viewer, "consumer");
  if (proof.size() != 32) return 3;
  std::puts("consumer: ok");
  return 0;
}
