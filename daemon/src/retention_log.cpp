#include "knotstream/daemon/retention_log.hpp"

#include <algorithm>
#include <cassert>

namespace knotstream::daemon {

retention_log::retention_log(std::chrono::steady_clock::duration retention, std::uint64_t max_bytes)
    : retention_(retention), max_bytes_(max_bytes) {}

void retention_log::append(logged_record r, std::chrono::steady_clock::time_point now) {
  if (!started_) {
    first_seq_ = r.seq;
    started_ = true;
  }
  assert(r.seq == next_seq());
  if (r.kind == record_kind::sync) sync_seqs_.push_back(r.seq);
  if (r.kind == record_kind::descriptor) descriptor_ = r;
  r.logged_at = now;
  r.stream_offset = appended_bytes_;
  appended_bytes_ += r.size();
  bytes_ += r.size();
  records_.push_back(std::move(r));
  trim(now);
}

void retention_log::trim(std::chrono::steady_clock::time_point now) {
  // Never trim past the newest SYNC: a late joiner must always find a place to start.
  const std::uint64_t keep_from = sync_seqs_.empty() ? first_seq_ : sync_seqs_.back();
  while (!records_.empty() && first_seq_ < keep_from) {
    const auto& front = records_.front();
    const bool too_old = now - front.logged_at > retention_;
    const bool too_big = bytes_ > max_bytes_;
    if (!too_old && !too_big) break;
    bytes_ -= front.size();
    records_.pop_front();
    ++first_seq_;
  }
  auto first_kept = std::lower_bound(sync_seqs_.begin(), sync_seqs_.end(), first_seq_);
  sync_seqs_.erase(sync_seqs_.begin(), first_kept);
}

const logged_record* retention_log::find(std::uint64_t seq) const noexcept {
  if (seq < first_seq_ || seq >= next_seq()) return nullptr;
  return &records_[static_cast<std::size_t>(seq - first_seq_)];
}

std::optional<std::uint64_t> retention_log::sync_at_or_before(std::uint64_t seq) const noexcept {
  auto it = std::upper_bound(sync_seqs_.begin(), sync_seqs_.end(), seq);
  if (it == sync_seqs_.begin()) return std::nullopt;
  return *std::prev(it);
}

std::optional<std::uint64_t> retention_log::oldest_sync() const noexcept {
  if (sync_seqs_.empty()) return std::nullopt;
  return sync_seqs_.front();
}

std::optional<std::uint64_t> retention_log::latest_sync() const noexcept {
  if (sync_seqs_.empty()) return std::nullopt;
  return sync_seqs_.back();
}

const logged_record* retention_log::current_descriptor() const noexcept {
  return descriptor_ ? &*descriptor_ : nullptr;
}

std::uint64_t retention_log::bytes_from(std::uint64_t seq) const noexcept {
  if (seq >= next_seq()) return 0;
  if (seq < first_seq_) seq = first_seq_;
  return appended_bytes_ - records_[static_cast<std::size_t>(seq - first_seq_)].stream_offset;
}

}  // namespace knotstream::daemon
