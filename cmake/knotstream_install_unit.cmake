# Run by `cmake --install` (install(SCRIPT) in daemon/CMakeLists.txt): makes knotstreamd.service
# from systemd/knotstreamd.service.in with the paths of this install, so `--prefix P` gives a unit
# whose ExecStart is P/bin/knotstreamd and whose --config is the file installed beside it.
# In: KNOTSTREAM_UNIT_IN, KNOTSTREAM_UNIT_OUT and the GNUInstallDirs values KNOTSTREAM_BINDIR,
# KNOTSTREAM_SYSCONFDIR, KNOTSTREAM_DOCDIR (relative: under CMAKE_INSTALL_PREFIX, the prefix of
# this install; absolute: as given).
foreach(_ks_dir BINDIR SYSCONFDIR DOCDIR)
  set(_ks_value "${KNOTSTREAM_${_ks_dir}}")
  if(NOT IS_ABSOLUTE "${_ks_value}")
    set(_ks_value "${CMAKE_INSTALL_PREFIX}/${_ks_value}")
  endif()
  cmake_path(ABSOLUTE_PATH _ks_value NORMALIZE)
  string(REGEX REPLACE "(.)/$" "\\1" _ks_value "${_ks_value}")
  set(KNOTSTREAM_FULL_${_ks_dir} "${_ks_value}")
endforeach()
configure_file("${KNOTSTREAM_UNIT_IN}" "${KNOTSTREAM_UNIT_OUT}" @ONLY)
