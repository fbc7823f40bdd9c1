# ctest driver (package.install_prefix): the whole install of this build, as a user or a package
# build does it, writes only under the prefix it is given, and the systemd unit it writes runs the
# daemon and config it installed.
#   1. cmake --install BUILD_DIR --prefix STAGE: every file under STAGE; the unit's ExecStart is
#      STAGE/bin/knotstreamd --config STAGE/etc/knotstream/knotstreamd.toml, both installed.
#   2. DESTDIR=STAGE_DESTDIR cmake --install BUILD_DIR --prefix /usr (a Debian package): every
#      file under STAGE_DESTDIR, and the unit names /usr/bin/knotstreamd (not the DESTDIR).
# Arguments: BUILD_DIR STAGE STAGE_DESTDIR.
cmake_minimum_required(VERSION 3.25)
function(install_into prefix root out_files)
  file(REMOVE_RECURSE "${root}")
  execute_process(COMMAND ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cmake --install --prefix ${prefix} failed (${rc}):\n${out}\n${err}")
  endif()
  # What cmake --install says it wrote ("-- Installing: PATH", "-- Up-to-date: PATH") ...
  string(REGEX MATCHALL "-- (Installing|Up-to-date): [^\n]*" _lines "${out}")
  if(NOT _lines)
    message(FATAL_ERROR "cmake --install --prefix ${prefix} named no file:\n${out}")
  endif()
  set(_files "")
  foreach(_l IN LISTS _lines)
    string(REGEX REPLACE "^-- [A-Za-z-]+: " "" _f "${_l}")
    string(FIND "${_f}" "${root}/" _at)
    if(NOT _at EQUAL 0)
      message(FATAL_ERROR "cmake --install --prefix ${prefix} wrote ${_f}: outside ${root}")
    endif()
    list(APPEND _files "${_f}")
  endforeach()
  # ... is everything there is under the root (nothing written without being named).
  file(GLOB_RECURSE _found "${root}/*")
  foreach(_f IN LISTS _found)
    if(NOT _f IN_LIST _files)
      message(FATAL_ERROR "${_f} is under ${root} but cmake --install did not name it")
    endif()
  endforeach()
  set(${out_files} "${_files}" PARENT_SCOPE)
endfunction()

function(expect_installed root)
  foreach(_rel bin/knotstreamd bin/knotstream bin/knotstream-sim lib/systemd/system/knotstreamd.service
               lib/udev/rules.d/99-knotstream.rules lib/sysusers.d/knotstream.conf
               etc/knotstream/knotstreamd.toml share/doc/knotstream/operations.md)
    if(NOT EXISTS "${root}/${_rel}")
      message(FATAL_ERROR "${root}/${_rel} was not installed")
    endif()
  endforeach()
endfunction()

function(expect_exec_start unit prefix)
  file(STRINGS "${unit}" _exec REGEX "^ExecStart=")
  set(_want "ExecStart=${prefix}/bin/knotstreamd --config ${prefix}/etc/knotstream/knotstreamd.toml")
  if(NOT _exec STREQUAL _want)
    message(FATAL_ERROR "${unit}: '${_exec}', expected '${_want}'")
  endif()
  file(STRINGS "${unit}" _left REGEX "@[A-Z_]+@")
  if(_left)
    message(FATAL_ERROR "${unit}: placeholders left: ${_left}")
  endif()
endfunction()

# 1. --prefix STAGE.
cmake_path(ABSOLUTE_PATH STAGE NORMALIZE)
install_into("${STAGE}" "${STAGE}" _files)
expect_installed("${STAGE}")
expect_exec_start("${STAGE}/lib/systemd/system/knotstreamd.service" "${STAGE}")

# 2. DESTDIR + --prefix /usr.
cmake_path(ABSOLUTE_PATH STAGE_DESTDIR NORMALIZE)
set(ENV{DESTDIR} "${STAGE_DESTDIR}")
install_into("/usr" "${STAGE_DESTDIR}/usr" _files_destdir)
unset(ENV{DESTDIR})
expect_installed("${STAGE_DESTDIR}/usr")
expect_exec_start("${STAGE_DESTDIR}/usr/lib/systemd/system/knotstreamd.service" "/usr")

list(LENGTH _files _n)
message(STATUS "${_n} files installed, all under ${STAGE}; the unit runs ${STAGE}/bin/knotstreamd")
