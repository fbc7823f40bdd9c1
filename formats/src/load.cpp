// The thin file-I/O shell around the pure readers and writers: whole files in, whole files out.
#include "knotstream/formats/load.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/csv.hpp"
#include "knotstream/formats/trc.hpp"

namespace knotstream::formats {
namespace {

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (auto& c : ext) {
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  }
  return ext;
}

error prefixed(const std::filesystem::path& path, const error& e) {
  return error{path.string() + ": " + e.message, e.offset};
}

result<void> write_file(const std::filesystem::path& path, const void* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return make_error(path.string() + ": cannot create: " + std::strerror(errno));
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) return make_error(path.string() + ": write failed: " + std::strerror(errno));
  return {};
}

}  // namespace

result<std::vector<std::uint8_t>> read_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return make_error(path.string() + ": " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot open: " + std::strerror(errno));
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) {
    return make_error(path.string() + ": read " + std::to_string(in.gcount()) + " of " +
                      std::to_string(size) + " bytes");
  }
  return bytes;
}

result<trajectory> load_recording(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".c3d" && ext != ".trc" && ext != ".csv") {
    return make_error(path.string() + ": unsupported extension '" + ext +
                      "' (readable: .c3d, .trc, .csv)");
  }
  auto bytes = read_file(path);
  if (!bytes) return bytes.err();
  if (ext == ".c3d") {
    auto r = read_c3d(*bytes);
    if (!r) return prefixed(path, r.err());
    return std::move(r->points);
  }
  const std::string_view text{reinterpret_cast<const char*>(bytes->data()), bytes->size()};
  if (ext == ".csv") {
    auto r = read_csv(text);
    if (!r) return prefixed(path, r.err());
    return std::move(*r);
  }
  auto r = read_trc(text);
  if (!r) return prefixed(path, r.err());
  return std::move(r->points);
}

result<void> save_recording(const trajectory& t, const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".c3d") {
    auto bytes = write_c3d(t);
    if (!bytes) return prefixed(path, bytes.err());
    return write_file(path, bytes->data(), bytes->size());
  }
  if (ext == ".trc") {
    auto text = write_trc(t);
    if (!text) return prefixed(path, text.err());
    return write_file(path, text->data(), text->size());
  }
  if (ext == ".csv") {
    const std::string text = write_csv(t);
    return write_file(path, text.data(), text.size());
  }
  return make_error(path.string() + ": unsupported extension '" + ext +
                    "' (writable: .c3d, .trc, .csv)");
}

}  // namespace knotstream::formats
