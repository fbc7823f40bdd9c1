// The small metadata helpers of c3d.hpp shared by the reader, the writer and their users.
#include "knotstream/formats/c3d.hpp"
#include "units.hpp"

namespace knotstream::formats {

std::string_view to_string(c3d_processor p) {
  switch (p) {
    case c3d_processor::intel: return "Intel";
    case c3d_processor::dec: return "DEC";
    case c3d_processor::mips: return "MIPS";
  }
  return "unknown";
}

std::string_view to_string(c3d_storage s) {
  switch (s) {
    case c3d_storage::int16: return "int16";
    case c3d_storage::float32: return "float";
  }
  return "unknown";
}

const c3d_parameter* c3d_group::find(std::string_view wanted) const {
  for (const auto& p : parameters) {
    if (detail::iequals(p.name, wanted)) return &p;
  }
  return nullptr;
}

const c3d_group* c3d_info::group(std::string_view wanted) const {
  for (const auto& g : groups) {
    if (detail::iequals(g.name, wanted)) return &g;
  }
  return nullptr;
}

const c3d_parameter* c3d_info::parameter(std::string_view group_name,
                                         std::string_view name) const {
  // Some writers emit a group twice; look in every group of that name, first match wins.
  for (const auto& g : groups) {
    if (!detail::iequals(g.name, group_name)) continue;
    if (const auto* p = g.find(name)) return p;
  }
  return nullptr;
}

}  // namespace knotstream::formats
