# ctest capi_stream_franck: a C program with its own FFmpeg decoder (tests/capi_stream.test.c)
# pushes every frame of VIDEO through slface_stream and writes the complete ELAN export; it
# must be what `slface annotate VIDEO -o OUT.eaf` writes: the same tiers and annotations
# (tests/tools/eaf_compare.cpp, through the library's EAF reader) and the same time-series CSV,
# byte for byte. The program also checks its first decoded frames against OpenCV's (FRAMES).
#   cmake -DSLFACE=... -DSTREAM=... -DCOMPARE=... -DVIDEO=... -DFRAMES=... -DWORK_DIR=... -P capi_stream_compare.cmake
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE status)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "${what} failed (${status})")
  endif()
endfunction()
run("slface annotate" ${SLFACE} annotate ${VIDEO} -o ${WORK_DIR}/annotate.eaf --quiet)
run("test_capi_stream" ${STREAM} ${VIDEO} ${WORK_DIR}/stream.eaf ${FRAMES})
run("slface_eaf_compare" ${COMPARE} ${WORK_DIR}/annotate.eaf ${WORK_DIR}/stream.eaf)
file(SHA256 ${WORK_DIR}/annotate_timeseries.csv expected)
file(SHA256 ${WORK_DIR}/stream_timeseries.csv actual)
if(NOT expected STREQUAL actual)
  message(FATAL_ERROR "the time-series CSVs differ: ${WORK_DIR}/annotate_timeseries.csv, ${WORK_DIR}/stream_timeseries.csv")
endif()
message("the time-series CSVs are the same")
file(REMOVE_RECURSE ${WORK_DIR})
