# libFuzzer targets (see fuzz/README.md and scripts/fuzz.sh). Built only with
# -DSLFACE_BUILD_FUZZERS=ON and clang: the library and its C ABI are then compiled with coverage
# instrumentation and ASan + UBSan, so use a build folder of their own (e.g. build-fuzz).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SLFACE_BUILD_FUZZERS needs clang for C and C++ (libFuzzer): configure with "
                      "CC=clang-14 CXX=clang++-14 (found ${CMAKE_C_COMPILER_ID} / ${CMAKE_CXX_COMPILER_ID})")
endif()

# Every UBSan report aborts (a finding), as an ASan one does.
set(SLFACE_FUZZ_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
foreach(lib slface_core slface_io slface_views slface_research slface_c)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${SLFACE_FUZZ_SANITIZE})
  target_link_options(${lib} PRIVATE ${SLFACE_FUZZ_SANITIZE})
endforeach()

function(slface_fuzzer name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${SLFACE_FUZZ_SANITIZE})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${SLFACE_FUZZ_SANITIZE})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  slface_warnings(${name})
endfunction()

slface_fuzzer(fuzz_eaf_read)
slface_fuzzer(fuzz_eaf_merge)
slface_fuzzer(fuzz_eaf_check)
slface_fuzzer(fuzz_video_read)
foreach(t fuzz_eaf_read fuzz_eaf_merge fuzz_eaf_check fuzz_video_read)
  target_link_libraries(${t} PRIVATE slface::slface)
endforeach()
target_link_libraries(fuzz_video_read PRIVATE opencv_core)

# The C ABI's image entry point, called from C as a C user would (any int as the format).
add_executable(fuzz_capi_image fuzz_capi_image.c)
# Linked as C++: the C ABI library (C++) needs the C++ parts of the UBSan runtime.
set_target_properties(fuzz_capi_image PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_compile_options(fuzz_capi_image PRIVATE -fsanitize=fuzzer ${SLFACE_FUZZ_SANITIZE})
target_link_options(fuzz_capi_image PRIVATE -fsanitize=fuzzer ${SLFACE_FUZZ_SANITIZE})
target_link_libraries(fuzz_capi_image PRIVATE slface::slface_c)
slface_warnings(fuzz_capi_image)

# Remakes the binary seeds of corpus/ from the sample media (see make_seeds.cpp).
add_executable(slface_fuzz_seeds make_seeds.cpp)
target_compile_features(slface_fuzz_seeds PRIVATE cxx_std_17)
target_link_libraries(slface_fuzz_seeds PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
slface_warnings(slface_fuzz_seeds)
