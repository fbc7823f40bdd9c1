# Tests mirror the source tree: one binary per module, each linking only that module.
add_subdirectory(support)
add_subdirectory(architecture)
foreach(_dir core formats codec protocol session client drivers sim daemon tools faults)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${_dir}/CMakeLists.txt" AND NOT _dir IN_LIST KNOTSTREAM_SKIP_MODULES)
    add_subdirectory(${_dir})
  endif()
endforeach()
