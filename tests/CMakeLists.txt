find_package(Catch2 REQUIRED)

add_library(slface_test_main STATIC catch_main.cpp)
target_link_libraries(slface_test_main PUBLIC Catch2::Catch2)
target_compile_definitions(slface_test_main PUBLIC
  SLFACE_TEST_MEDIA_DIR="${SLFACE_MEDIA_DIR}"
  SLFACE_TEST_SHARED_DIR="${SLFACE_SHARED_DIR}"
  SLFACE_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  SLFACE_TEST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
  SLFACE_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_include_directories(slface_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# One Catch2 program per component; each is one ctest test.
function(slface_catch_test name)
  add_executable(test_${name} ${name}.test.cpp ${ARGN})
  target_link_libraries(test_${name} PRIVATE slface::slface slface_test_main opencv_imgproc opencv_imgcodecs opencv_videoio)
  slface_warnings(test_${name})
  add_test(NAME ${name} COMMAND test_${name})
endfunction()

slface_catch_test(smoothing)
slface_catch_test(segments)
slface_catch_test(landmarks)
slface_catch_test(tracking)
slface_catch_test(headpose)
slface_catch_test(video)
slface_catch_test(elan)
slface_catch_test(svm)
slface_catch_test(pose_features)
slface_catch_test(ensemble)
slface_catch_test(ensemble_mouth)
slface_catch_test(landmark_ensemble)
slface_catch_test(features)
slface_catch_test(states)
slface_catch_test(events)
slface_catch_test(plot)
slface_catch_test(eaf_merge)
slface_catch_test(annotate_export)
slface_catch_test(cli)
if(TARGET slface_synth_core)
  slface_catch_test(synth)
  target_link_libraries(test_synth PRIVATE slface_synth_core)
  slface_catch_test(pose_cli)
  add_dependencies(test_pose_cli slface_cli slface_synth)
endif()
add_dependencies(test_cli slface_cli)

# Fixtures for the C ABI's tests: C and stdlib Python cannot decode PNG or MP4 themselves.
add_executable(slface_to_ppm tools/to_ppm.cpp)
target_compile_features(slface_to_ppm PRIVATE cxx_std_17)
target_link_libraries(slface_to_ppm PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
slface_warnings(slface_to_ppm)
add_test(NAME capi_fixture_astronaut
  COMMAND slface_to_ppm /usr/lib/python3/dist-packages/skimage/data/astronaut.png
          ${CMAKE_CURRENT_BINARY_DIR}/fixtures/astronaut.ppm)
add_test(NAME capi_fixture_clip
  COMMAND slface_to_ppm --clip ${SLFACE_MEDIA_DIR}/franck.mp4 ${CMAKE_CURRENT_BINARY_DIR}/fixtures/franck_100.mp4 100)
set_tests_properties(capi_fixture_astronaut capi_fixture_clip PROPERTIES FIXTURES_SETUP capi_media)

# The C ABI from plain C99, strictly.
add_executable(test_capi_c capi.test.c)
target_link_libraries(test_capi_c PRIVATE slface::slface_c)
target_compile_options(test_capi_c PRIVATE -std=c99 -Wall -Wextra -pedantic -Werror)
set_target_properties(test_capi_c PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_definitions(test_capi_c PRIVATE
  SLFACE_TEST_MEDIA_DIR="${SLFACE_MEDIA_DIR}"
  SLFACE_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_test(NAME capi_c COMMAND test_capi_c)

# The C ABI from Python through ctypes (the example module and its test).
find_program(SLFACE_PYTHON NAMES python3 REQUIRED)
add_test(NAME capi_python
  COMMAND ${SLFACE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/capi_python_test.py)
set_tests_properties(capi_c capi_python PROPERTIES FIXTURES_REQUIRED capi_media)
# Under SLFACE_SANITIZE the (uninstrumented) interpreter needs the ASan runtime first in its
# library list; leak checking is off for it alone, since LeakSanitizer cannot tell CPython's
# deliberate leaks at exit from ours (capi_c checks the same C ABI for leaks).
set(capi_python_sanitize "")
if(SLFACE_SANITIZE)
  set(capi_python_sanitize ";LD_PRELOAD=${SLFACE_ASAN_RUNTIME};LSAN_OPTIONS=detect_leaks=0")
endif()
set_tests_properties(capi_python PROPERTIES ENVIRONMENT
  "PYTHONDONTWRITEBYTECODE=1;SLFACE_C_LIBRARY=$<TARGET_FILE:slface_c>;SLFACE_MEDIA_DIR=${SLFACE_MEDIA_DIR};PYTHONPATH=${PROJECT_SOURCE_DIR}/examples/python;SLFACE_TEST_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/scratch${capi_python_sanitize}")

# A small consumer built against the installed package (find_package and pkg-config).
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
add_dependencies(test_landmark_ensemble slface_cli)
add_dependencies(test_annotate_export slface_cli)
slface_catch_test(eaf_limits)
slface_catch_test(eaf_compat)
add_dependencies(test_eaf_compat slface_cli)
slface_catch_test(input_limits)
add_dependencies(test_input_limits slface_cli)
slface_catch_test(cli_outputs)
add_dependencies(test_cli_outputs slface_cli)

# The installed tree, moved elsewhere, runs `slface pose` and `slface annotate` with its own
# models (no SLFACE_MODELS_DIR, no source tree), and SLFACE_MODELS_DIR overrides them.
add_test(NAME install_relocated
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_relocated
    -DMEDIA_DIR=${SLFACE_MEDIA_DIR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_relocation_test.cmake)
set_tests_properties(install_relocated PROPERTIES TIMEOUT 600)
slface_catch_test(fuzz_regressions ../fuzz/fuzz_eaf_read.cpp ../fuzz/fuzz_eaf_merge.cpp ../fuzz/fuzz_eaf_check.cpp ../fuzz/fuzz_video_read.cpp ../fuzz/fuzz_capi_image.c)
target_link_libraries(test_fuzz_regressions PRIVATE slface::slface_c)
target_compile_definitions(test_fuzz_regressions PRIVATE SLFACE_FUZZ_NO_MAIN)

# The layers: no file includes a header of a higher layer, and the checker catches one that does.
add_test(NAME layers COMMAND ${SLFACE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --self-test ${PROJECT_SOURCE_DIR})
slface_catch_test(track_exports)
add_dependencies(test_track_exports slface_cli)

# The one CSV quoter (src/core/csv_text.hpp) and the CSV files that use it.
slface_catch_test(csv_text)
add_dependencies(test_csv_text slface_cli)
# Functions of at most about 80 lines (an allow-list for files being reshaped), with a self-test.
add_test(NAME function_length COMMAND ${SLFACE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_function_length.py --self-test ${PROJECT_SOURCE_DIR})
# The one still-image face finder (slface/face/still_faces.hpp).
slface_catch_test(still_faces)
