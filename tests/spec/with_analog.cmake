# spec.python_decoder_gives_*_with_analog: write the recording with analog records (WRITE IN OUT),
# then decode_recording.py must read it and give the vector's CSV.
execute_process(COMMAND ${WRITE} ${IN} ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "with_analog failed (${rc})")
endif()
execute_process(COMMAND ${PYTHON} ${READER} ${OUT} --expect ${EXPECT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "decode_recording.py failed (${rc})")
endif()
