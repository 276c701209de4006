# SLFACE_SANITIZE=ON: every target of the project is compiled and linked with AddressSanitizer
# and UndefinedBehaviorSanitizer; an undefined-behaviour finding aborts (no recovery), so a test
# that hits one fails. Used by `scripts/test.sh --sanitize` (build-asan/), which also sets the
# run-time options (ASAN_OPTIONS, UBSAN_OPTIONS, LSAN_OPTIONS with cmake/lsan.supp).
#
# SLFACE_ASAN_RUNTIME: the compiler's libasan.so, for programs that are not built here but load
# libslface (Python through ctypes): they need it first in the library list (LD_PRELOAD).
if(SLFACE_SANITIZE)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    message(FATAL_ERROR "SLFACE_SANITIZE needs gcc or clang")
  endif()
  set(SLFACE_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_compile_options(${SLFACE_SANITIZE_FLAGS})
  add_link_options(-fsanitize=address,undefined)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
    OUTPUT_VARIABLE SLFACE_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
  get_filename_component(_slface_asan "${SLFACE_ASAN_RUNTIME}" REALPATH)
  if(NOT EXISTS "${_slface_asan}")
    message(FATAL_ERROR "SLFACE_SANITIZE: the compiler's libasan.so was not found")
  endif()
  # Cached so that the test scripts (tests/consumer/*.cmake) can read it with load_cache().
  set(SLFACE_ASAN_RUNTIME "${_slface_asan}" CACHE INTERNAL "the ASan runtime of SLFACE_SANITIZE")
  message(STATUS "libslface: ASan + UBSan build (runtime ${SLFACE_ASAN_RUNTIME})")
endif()
