# Installs the build into a scratch prefix, then builds and runs a small consumer against it
# twice: with find_package(slface) (C++ and C targets) and with pkg-config (C ABI).
#   cmake -DSOURCE_DIR=... -DBUILD_DIR=... -DWORK_DIR=... -P run_consumer_test.cmake
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")

# A sanitizer build's libraries need the ASan runtime first in the consumer's library list: the
# consumers are then built with the same sanitizers.
load_cache("${BUILD_DIR}" READ_WITH_PREFIX cache_ SLFACE_SANITIZE)
set(sanitize "")
set(sanitize_cmake "")
if(cache_SLFACE_SANITIZE)
  set(sanitize -fsanitize=address,undefined)
  set(sanitize_cmake "-DCMAKE_C_FLAGS=${sanitize}" "-DCMAKE_CXX_FLAGS=${sanitize}")
endif()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f include/slface/slface.hpp include/slface/slface.h include/slface/version.h
          lib/libslface_core.so lib/libslface_io.so lib/libslface_views.so lib/libslface_research.so
          lib/libslface_c.so lib/cmake/slface/slfaceConfig.cmake
          lib/pkgconfig/slface.pc share/slface/models/mean_face_68.txt bin/slface)
  file(GLOB found "${prefix}/${f}" "${prefix}/lib/*/${f}")
  string(REPLACE "lib/" "lib/x86_64-linux-gnu/" alt "${f}")
  if(NOT EXISTS "${prefix}/${f}" AND NOT EXISTS "${prefix}/${alt}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()

run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/consumer/project" -B "${WORK_DIR}/build"
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release ${sanitize_cmake})
run(${CMAKE_COMMAND} --build "${WORK_DIR}/build")
run("${WORK_DIR}/build/consumer_cpp")
message(STATUS "C++ consumer: ${last_output}")
run("${WORK_DIR}/build/consumer_c")
message(STATUS "C consumer: ${last_output}")

# pkg-config, as a C program outside CMake would use it.
file(GLOB pcdirs "${prefix}/lib/pkgconfig" "${prefix}/lib/*/pkgconfig")
find_program(PKG_CONFIG pkg-config REQUIRED)
find_program(CC NAMES cc gcc REQUIRED)
set(ENV{PKG_CONFIG_PATH} "${pcdirs}")
run(${PKG_CONFIG} --cflags --libs slface)
string(STRIP "${last_output}" flags)
separate_arguments(flags UNIX_COMMAND "${flags}")
run(${CC} -std=c99 -Wall -Wextra -pedantic -Werror ${sanitize} "${SOURCE_DIR}/tests/consumer/project/consumer.c"
    ${flags} -o "${WORK_DIR}/consumer_pkgconfig")
file(GLOB libdirs "${prefix}/lib" "${prefix}/lib/*-linux-gnu")
string(REPLACE ";" ":" libpath "${libdirs}")
run(${CMAKE_COMMAND} -E env "LD_LIBRARY_PATH=${libpath}" "${WORK_DIR}/consumer_pkgconfig")
message(STATUS "pkg-config consumer: ${last_output}")
