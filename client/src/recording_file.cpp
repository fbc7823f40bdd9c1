#include "knotstream/client/recording_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <variant>

#include "knotstream/protocol/encoder.hpp"

namespace knotstream::client {
namespace {

error io_error(const std::string& what, const std::filesystem::path& path) {
  return make_error(what + " " + path.string() + ": " + std::strerror(errno));
}

}  // namespace

result<recording_summary> read_recording_file(const std::filesystem::path& path,
                                              const std::function<void(const protocol::record&)>& on_record) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return io_error("cannot open", path);
  protocol::recording_reader reader;
  recording_summary summary;
  std::vector<std::uint8_t> chunk(1 << 20);
  std::vector<protocol::record> records;
  std::vector<std::uint64_t> sizes;
  for (;;) {
    const std::size_t n = std::fread(chunk.data(), 1, chunk.size(), f);
    if (n == 0) break;
    summary.file_size += n;
    records.clear();
    sizes.clear();
    (void)reader.feed(std::span(chunk).first(n), records, &sizes);
    for (std::size_t i = 0; i < records.size(); ++i) {
      const auto& r = records[i];
      if (i < sizes.size()) summary.bytes_by_type[protocol::type_of(r.body)] += sizes[i];
      ++summary.records;
      if (const auto* st = std::get_if<protocol::stats>(&r.body)) {
        if (auto stop = recorder_stop_of(*st)) summary.stopped = stop;
      } else if (!std::holds_alternative<protocol::index>(r.body)) {
        summary.stopped.reset();  // the recording went on after the stop (record --append)
      }
      if (on_record) on_record(r);
    }
  }
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) return io_error("cannot read", path);
  (void)reader.finish();  // a damaged block length is damage, not a cut (spec §9.5)
  summary.complete_size = reader.complete_offset();
  summary.discarded_bytes = reader.discarded_bytes();
  summary.corruption = reader.failure();
  summary.sync_points = reader.sync_points();
  summary.state = reader.state();
  summary.position = reader.position();
  summary.version = reader.version();
  return summary;
}

recording_file_writer::~recording_file_writer() {
  if (file_) std::fclose(file_);
}

result<void> recording_file_writer::create(const std::filesystem::path& path,
                                           const protocol::recording_options& options) {
  if (file_) return make_error("recording_file_writer already open");
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) return io_error("cannot create", path);
  buffer_.clear();
  writer_ = protocol::recording_writer{options};
  writer_.begin(buffer_);
  return flush();
}

result<protocol::session_validator> recording_file_writer::open_append(const std::filesystem::path& path,
                                                                       const protocol::recording_options& fresh) {
  if (file_) return make_error("recording_file_writer already open");
  auto summary = read_recording_file(path, nullptr);
  if (!summary) return summary.err();
  if (summary->corruption) return make_error("cannot append to " + path.string() + ": " + summary->corruption->describe());
  // Cut off a record left partial by a crash, so the next one starts on a record boundary.
  std::error_code ec;
  std::filesystem::resize_file(path, summary->complete_size, ec);
  if (ec) return make_error("cannot truncate " + path.string() + ": " + ec.message());
  file_ = std::fopen(path.c_str(), "ab");
  if (!file_) return io_error("cannot open", path);
  if (summary->complete_size == 0) {
    // Nothing complete, not even the header: start the file afresh.
    buffer_.clear();
    writer_ = protocol::recording_writer{fresh};
    writer_.begin(buffer_);
    if (auto ok = flush(); !ok) return ok.err();
    return protocol::session_validator{};
  }
  writer_.resume(summary->position);
  return summary->state;
}

result<void> recording_file_writer::append(const protocol::message& m, std::uint16_t flags) {
  if (!file_) return make_error("recording_file_writer not open");
  return writer_.append(m, buffer_, flags);
}

result<void> recording_file_writer::flush(bool durable) {
  if (!file_) return make_error("recording_file_writer not open");
  writer_.flush(buffer_);  // a version 2 file: close the open block
  if (!buffer_.empty()) {
    const std::size_t n = std::fwrite(buffer_.data(), 1, buffer_.size(), file_);
    if (n != buffer_.size()) {
      // Keep what was not written: a later flush retries it (disk full is reported, not fatal).
      buffer_.erase(buffer_.begin(), buffer_.begin() + std::ptrdiff_t(n));
      return make_error(std::string("write failed: ") + std::strerror(errno));
    }
    buffer_.clear();
  }
  if (std::fflush(file_) != 0) return make_error(std::string("flush failed: ") + std::strerror(errno));
  if (durable && ::fsync(fileno(file_)) != 0) return make_error(std::string("fsync failed: ") + std::strerror(errno));
  return {};
}

result<void> recording_file_writer::close(bool with_index) {
  if (!file_) return make_error("recording_file_writer not open");
  result<void> r;
  if (with_index) r = writer_.finish(buffer_);
  if (auto f = flush(true); r.ok() && !f.ok()) r = f;
  if (std::fclose(file_) != 0 && r.ok()) r = make_error(std::string("close failed: ") + std::strerror(errno));
  file_ = nullptr;
  return r;
}

}  // namespace knotstream::client
