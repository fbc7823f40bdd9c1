# Tests mirror the source tree: one binary per module, each linking only that module.
add_subdirectory(support)
add_subdirectory(architecture)
foreach(_dir core formats codec protocol session client drivers sim daemon tools faults)
  add_subdirectory(${_dir})
endforeach()
