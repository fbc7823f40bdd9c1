# The test vectors of docs/test-vectors/ (README.md there) cannot go stale: they are regenerated
# from the codec golden streams and the command-line tool and compared byte for byte, and an
# independent decoder written from the spec (decode_stream.py, Python standard library only)
# decodes the codec vectors to exactly the expected CSV, and the recordings (decode_recording.py)
# to theirs.
add_executable(codec_vectors codec_vectors.cpp)
knotstream_target_defaults(codec_vectors)
target_link_libraries(codec_vectors PRIVATE knotstream::codec knotstream::codec_reference knotstream::formats)

set(_vectors ${PROJECT_SOURCE_DIR}/docs/test-vectors)
set(_golden ${PROJECT_SOURCE_DIR}/tests/codec/golden)
add_test(NAME spec.test_vectors_are_current
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_vectors.sh check $<TARGET_FILE:knotstream>
                 $<TARGET_FILE:codec_vectors> ${_golden} ${_vectors} ${CMAKE_CURRENT_BINARY_DIR}/vectors)
set_tests_properties(spec.test_vectors_are_current PROPERTIES LABELS spec TIMEOUT 120)

# A recording vector with the channel table and the analog records added (with_analog.cpp).
add_executable(with_analog with_analog.cpp)
knotstream_target_defaults(with_analog)
target_link_libraries(with_analog PRIVATE knotstream::protocol)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  foreach(_v v1 v2 v2_batch2 v3 v3_noise)
    string(REPLACE "_" "-" _csv "codec-${_v}.csv")
    add_test(NAME spec.python_decoder_gives_codec_${_v}_csv
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/decode_stream.py
                     ${_golden}/stream_${_v}.hex --expect ${_vectors}/${_csv})
    set_tests_properties(spec.python_decoder_gives_codec_${_v}_csv PROPERTIES LABELS spec TIMEOUT 120)
  endforeach()
  # The recordings, by a reader of the protocol spec on top of the same codec decoder.
  foreach(_f stream-v1 stream-v2 offline sync)
    string(REPLACE "-" "_" _name "${_f}")
    add_test(NAME spec.python_decoder_gives_${_name}_csv
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/decode_recording.py
                     ${_vectors}/${_f}.ksr --expect ${_vectors}/${_f}.csv)
    set_tests_properties(spec.python_decoder_gives_${_name}_csv PROPERTIES LABELS spec TIMEOUT 120)
  endforeach()
  # The same recordings with a channel table and PARAMETERS, ANALOG_SETUP and ANALOG records
  # (docs/protocol.md §4.12.1, §4.21-4.23) decode to the same CSV.
  foreach(_f stream-v1 stream-v2)
    string(REPLACE "-" "_" _name "${_f}")
    add_test(NAME spec.python_decoder_gives_${_name}_csv_with_analog
             COMMAND ${CMAKE_COMMAND} -DWRITE=$<TARGET_FILE:with_analog> -DPYTHON=${Python3_EXECUTABLE}
                     -DREADER=${CMAKE_CURRENT_SOURCE_DIR}/decode_recording.py -DIN=${_vectors}/${_f}.ksr
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/${_f}-analog.ksr -DEXPECT=${_vectors}/${_f}.csv
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/with_analog.cmake)
    set_tests_properties(spec.python_decoder_gives_${_name}_csv_with_analog PROPERTIES LABELS spec TIMEOUT 120)
  endforeach()
endif()
