#include "knotstream/client/recording_file.hpp"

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

recording_file_writer::~recording_file_writer() = default;

result<void> recording_file_writer::create(const std::filesystem::path& path,
                                           const protocol::recording_options& options) {
  if (sink_) return make_error("recording_file_writer already open");
  auto sink = file_sink::create(path);
  if (!sink) return sink.err();
  return create(std::move(*sink), options);
}

result<void> recording_file_writer::create(std::unique_ptr<byte_sink> sink,
                                           const protocol::recording_options& options) {
  if (sink_) return make_error("recording_file_writer already open");
  sink_ = std::move(sink);
  buffer_.clear();
  cuts_.clear();
  written_ = 0;
  tail_dirty_ = false;
  writer_ = protocol::recording_writer{options};
  writer_.begin(buffer_);
  take(0);
  return flush();
}

result<protocol::session_validator> recording_file_writer::open_append(const std::filesystem::path& path,
                                                                       const protocol::recording_options& fresh) {
  if (sink_) return make_error("recording_file_writer already open");
  auto summary = read_recording_file(path, nullptr);
  if (!summary) return summary.err();
  if (summary->corruption) return make_error("cannot append to " + path.string() + ": " + summary->corruption->describe());
  // Cut off a record left partial by a crash, so the next one starts on a record boundary.
  std::error_code ec;
  std::filesystem::resize_file(path, summary->complete_size, ec);
  if (ec) return make_error("cannot truncate " + path.string() + ": " + ec.message());
  if (summary->complete_size == 0) {
    // Nothing complete, not even the header: start the file afresh.
    auto sink = file_sink::create(path);
    if (!sink) return sink.err();
    if (auto ok = create(std::move(*sink), fresh); !ok) return ok.err();
    return protocol::session_validator{};
  }
  auto sink = file_sink::append_to(path);
  if (!sink) return sink.err();
  sink_ = std::move(*sink);
  buffer_.clear();
  cuts_.clear();
  written_ = summary->complete_size;
  tail_dirty_ = false;
  writer_.resume(summary->position);
  return summary->state;
}

void recording_file_writer::take(std::size_t before) {
  if (buffer_.size() > before) cuts_.push_back(buffer_.size());
}

result<void> recording_file_writer::append(const protocol::message& m, std::uint16_t flags) {
  if (!sink_) return make_error("recording_file_writer not open");
  const std::size_t before = buffer_.size();
  auto ok = writer_.append(m, buffer_, flags);
  take(before);
  return ok;
}

result<void> recording_file_writer::flush(bool durable) {
  if (!sink_) return make_error("recording_file_writer not open");
  const std::size_t before = buffer_.size();
  writer_.flush(buffer_);  // a version 2 file: close the open block
  take(before);
  // A failed write the file could not be cut back from: cut it now, or write nothing after it.
  if (tail_dirty_) {
    if (auto t = sink_->truncate(written_); !t) return t;
    tail_dirty_ = false;
  }
  if (!buffer_.empty()) {
    const auto w = sink_->write(buffer_);
    if (w.failure || w.written < buffer_.size()) {
      // Keep the whole records or blocks that went in; cut the file back to the end of the last
      // of them, and hold the rest (the same bytes are written again by the next flush).
      std::size_t kept = 0, units = 0;
      while (units < cuts_.size() && cuts_[units] <= w.written) kept = cuts_[units++];
      if (w.written > kept) {
        if (auto t = sink_->truncate(written_ + kept); !t) tail_dirty_ = true;
      }
      written_ += kept;
      buffer_.erase(buffer_.begin(), buffer_.begin() + std::ptrdiff_t(kept));
      cuts_.erase(cuts_.begin(), cuts_.begin() + std::ptrdiff_t(units));
      for (auto& c : cuts_) c -= kept;
      return w.failure ? *w.failure : make_error("write took " + std::to_string(w.written) + " of " +
                                                 std::to_string(buffer_.size() + kept) + " bytes");
    }
    written_ += buffer_.size();
    buffer_.clear();
    cuts_.clear();
  }
  if (durable) return sink_->sync();
  return {};
}

result<void> recording_file_writer::close(bool with_index) {
  if (!sink_) return make_error("recording_file_writer not open");
  result<void> r;
  if (with_index) {
    const std::size_t before = buffer_.size();
    r = writer_.finish(buffer_);
    take(before);
  }
  if (auto f = flush(true); r.ok() && !f.ok()) r = f;
  if (auto c = sink_->close(); r.ok() && !c.ok()) r = c;
  sink_.reset();
  return r;
}

}  // namespace knotstream::client
