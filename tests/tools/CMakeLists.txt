# The knotstream command-line tool, end to end on real recordings.
add_test(NAME tools.compress_decode_every_corpus_recording_within_bound
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compress_roundtrip.sh $<TARGET_FILE:knotstream>
                 ${KNOTSTREAM_CORPUS_DIR} ${PROJECT_SOURCE_DIR}/sim/data/Capture0002.c3d)
