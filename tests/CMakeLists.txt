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
slface_catch_test(pipeline)
slface_catch_test(track_frames)
if(TARGET slface_synth_core)
  slface_catch_test(synth)
  target_link_libraries(test_synth PRIVATE slface_synth_core)
  slface_catch_test(pose_cli)
  add_dependencies(test_pose_cli slface_cli slface_synth)
endif()
add_dependencies(test_cli slface_cli)
slface_catch_test(help)
add_dependencies(test_help slface_cli)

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

# The C ABI from Python through the slface package (python/), installed into a venv in the build
# tree by the python_venv test (at the end of this file).
find_program(SLFACE_PYTHON NAMES python3 REQUIRED)
set(SLFACE_PYTHON_VENV ${CMAKE_CURRENT_BINARY_DIR}/python_venv)
add_test(NAME capi_python
  COMMAND ${SLFACE_PYTHON_VENV}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/capi_python_test.py)
set_tests_properties(capi_c PROPERTIES FIXTURES_REQUIRED capi_media)
set_tests_properties(capi_python PROPERTIES FIXTURES_REQUIRED "capi_media;python_venv")
# Under SLFACE_SANITIZE the (uninstrumented) interpreter needs the ASan runtime first in its
# library list, and the C++ runtime right after it: ASan finds the real __cxa_throw only in a
# library loaded when it starts, and python3 does not link libstdc++ (without it the first C++
# exception aborts: "CHECK failed: asan_interceptors.cpp:320 ... real___cxa_throw"). Leak
# checking is off for it alone, since LeakSanitizer cannot tell CPython's deliberate leaks at
# exit from ours (capi_c checks the same C ABI for leaks). The python_* tests use the same.
set(capi_python_sanitize "")
if(SLFACE_SANITIZE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
    OUTPUT_VARIABLE _slface_stdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  get_filename_component(_slface_stdcxx "${_slface_stdcxx}" REALPATH)
  set(capi_python_sanitize ";LD_PRELOAD=${SLFACE_ASAN_RUNTIME}:${_slface_stdcxx};LSAN_OPTIONS=detect_leaks=0")
endif()
set_tests_properties(capi_python PROPERTIES ENVIRONMENT
  "PYTHONDONTWRITEBYTECODE=1;SLFACE_C_LIBRARY=$<TARGET_FILE:slface_c>;SLFACE_MEDIA_DIR=${SLFACE_MEDIA_DIR};SLFACE_TEST_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/scratch${capi_python_sanitize}")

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
slface_catch_test(batch)
add_dependencies(test_batch slface_cli slface_to_ppm slface_eaf_compare)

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
slface_catch_test(state_classifier)
target_include_directories(test_state_classifier PRIVATE ${PROJECT_SOURCE_DIR}/src)

# ---- issue 10: the C ABI grows (capi/). A strict C99 program, as test_capi_c.
function(slface_strict_c target)
  target_link_libraries(${target} PRIVATE slface::slface_c)
  target_compile_options(${target} PRIVATE -std=c99 -Wall -Wextra -pedantic -Werror)
  set_target_properties(${target} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
endfunction()

# The unchanged v1 test compiled against the v1 header (tests/capi_v1), linked with today's
# library; its own fixtures' paths and scratch folder, so that it can run beside capi_c.
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/capi_v1)  # the test makes only its scratch/ inside
add_executable(test_capi_v1 capi.test.c capi_v1/check_v1_header.c)
target_include_directories(test_capi_v1 BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/capi_v1)
slface_strict_c(test_capi_v1)
target_compile_definitions(test_capi_v1 PRIVATE
  SLFACE_TEST_MEDIA_DIR="${SLFACE_MEDIA_DIR}"
  SLFACE_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}/capi_v1")
add_test(NAME capi_v1 COMMAND test_capi_v1)
set_tests_properties(capi_v1 PROPERTIES FIXTURES_REQUIRED capi_media ENVIRONMENT
  "SLFACE_TEST_ASTRONAUT_PPM=${CMAKE_CURRENT_BINARY_DIR}/fixtures/astronaut.ppm;SLFACE_TEST_CLIP=${CMAKE_CURRENT_BINARY_DIR}/fixtures/franck_100.mp4")
add_test(NAME capi_v1_frozen COMMAND ${SLFACE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/capi_v1/check_frozen.py ${PROJECT_SOURCE_DIR})
set_tests_properties(capi_v1_frozen PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME capi_symbols COMMAND ${SLFACE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/capi_symbols.py ${PROJECT_SOURCE_DIR} $<TARGET_FILE:slface_c>)

# Each component alone on photos and on cap13_edit2.mp4 frames gives the pipeline's numbers.
foreach(photo audrey SeanConnery cage obama4_crop franck_01829 joconde)
  add_test(NAME capi_fixture_photo_${photo}
    COMMAND slface_to_ppm ${SLFACE_MEDIA_DIR}/${photo}.jpg ${CMAKE_CURRENT_BINARY_DIR}/fixtures/photos/${photo}.ppm)
  set_tests_properties(capi_fixture_photo_${photo} PROPERTIES FIXTURES_SETUP capi_components_media)
endforeach()
add_test(NAME capi_fixture_cap13_frames
  COMMAND slface_to_ppm --frames ${SLFACE_MEDIA_DIR}/cap13_edit2.mp4 ${CMAKE_CURRENT_BINARY_DIR}/fixtures/cap13_60.ppm 60)
set_tests_properties(capi_fixture_cap13_frames PROPERTIES FIXTURES_SETUP capi_components_media)
add_executable(test_capi_components capi_components.test.c)
slface_strict_c(test_capi_components)
target_link_libraries(test_capi_components PRIVATE m)
target_compile_definitions(test_capi_components PRIVATE SLFACE_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  SLFACE_TEST_MEDIA_DIR="${SLFACE_MEDIA_DIR}")
add_test(NAME capi_components COMMAND test_capi_components)
set_tests_properties(capi_components PROPERTIES FIXTURES_REQUIRED capi_components_media)

# A C program that decodes franck.mp4 itself (FFmpeg's libraries through pkg-config) and
# streams every frame gets what `slface annotate` writes.
add_executable(slface_eaf_compare tools/eaf_compare.cpp)
target_link_libraries(slface_eaf_compare PRIVATE slface_io)
slface_warnings(slface_eaf_compare)
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(SLFACE_LIBAV IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
endif()
if(SLFACE_LIBAV_FOUND)
  add_executable(test_capi_stream capi_stream.test.c)
  slface_strict_c(test_capi_stream)
  target_link_libraries(test_capi_stream PRIVATE PkgConfig::SLFACE_LIBAV m)
  add_test(NAME capi_fixture_franck_frames
    COMMAND slface_to_ppm --frames ${SLFACE_MEDIA_DIR}/franck.mp4 ${CMAKE_CURRENT_BINARY_DIR}/fixtures/franck_48.ppm 48)
  set_tests_properties(capi_fixture_franck_frames PROPERTIES FIXTURES_SETUP capi_stream_media)
  add_test(NAME capi_stream_franck
    COMMAND ${CMAKE_COMMAND} -DSLFACE=$<TARGET_FILE:slface_cli> -DSTREAM=$<TARGET_FILE:test_capi_stream>
      -DCOMPARE=$<TARGET_FILE:slface_eaf_compare> -DVIDEO=${SLFACE_MEDIA_DIR}/franck.mp4
      -DFRAMES=${CMAKE_CURRENT_BINARY_DIR}/fixtures/franck_48.ppm -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/scratch/capi_stream
      -P ${CMAKE_CURRENT_SOURCE_DIR}/capi_stream_compare.cmake)
  set_tests_properties(capi_stream_franck PROPERTIES FIXTURES_REQUIRED capi_stream_media TIMEOUT 900)
  add_dependencies(test_capi_stream slface_cli slface_eaf_compare slface_to_ppm)
else()
  message(STATUS "libavformat, libavcodec, libswscale or libavutil not found (pkg-config): no test capi_stream_franck")
endif()
if(TARGET example_face_components)
  add_test(NAME capi_example_face_components
    COMMAND example_face_components ${CMAKE_CURRENT_BINARY_DIR}/fixtures/photos/audrey.ppm)
  set_tests_properties(capi_example_face_components PROPERTIES FIXTURES_REQUIRED capi_components_media
    PASS_REGULAR_EXPRESSION "svr_yaw_pitch_roll [-0-9.]+ [-0-9.]+ [-0-9.]+.*\nMi [-0-9.]+")
endif()

# The Python package (python/): pip-installed offline into a fresh venv with the system's
# site-packages (python_venv, as python/README.md says), then tested on real photos and video
# against this build's libslface_c (python_package; capi_python above uses the same venv). The
# interpreter is Debian's python3 (numpy, setuptools, wheel, venv), found first at /usr/bin.
if(NOT SLFACE_PACKAGE_PYTHON)
  set(SLFACE_PACKAGE_PYTHON ${SLFACE_PYTHON})
  foreach(candidate /usr/bin/python3 ${SLFACE_PYTHON})
    execute_process(COMMAND ${candidate} -c "import numpy, setuptools, wheel, venv"
      RESULT_VARIABLE _slface_py_rc OUTPUT_QUIET ERROR_QUIET)
    if(_slface_py_rc EQUAL 0)
      set(SLFACE_PACKAGE_PYTHON ${candidate})
      break()
    endif()
  endforeach()
endif()
add_executable(slface_video_frames tools/video_frames.cpp)
target_link_libraries(slface_video_frames PRIVATE slface_core opencv_imgproc)
slface_warnings(slface_video_frames)
add_test(NAME python_venv
  COMMAND ${SLFACE_PACKAGE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_venv.py ${PROJECT_SOURCE_DIR}/python ${SLFACE_PYTHON_VENV})
set_tests_properties(python_venv PROPERTIES FIXTURES_SETUP python_venv TIMEOUT 300)
add_test(NAME python_package
  COMMAND ${SLFACE_PYTHON_VENV}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/python_package_test.py)
set_tests_properties(python_package PROPERTIES FIXTURES_REQUIRED "capi_media;python_venv" TIMEOUT 1200)
set_tests_properties(python_venv python_package PROPERTIES ENVIRONMENT
  "PYTHONDONTWRITEBYTECODE=1;SLFACE_C_LIBRARY=$<TARGET_FILE:slface_c>;SLFACE_MEDIA_DIR=${SLFACE_MEDIA_DIR};SLFACE_TEST_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/scratch;SLFACE_TEST_TO_PPM=$<TARGET_FILE:slface_to_ppm>;SLFACE_TEST_VIDEO_FRAMES=$<TARGET_FILE:slface_video_frames>;SLFACE_EXAMPLES_DIR=${PROJECT_SOURCE_DIR}/examples/python;SLFACE_SHARED_DIR=${SLFACE_SHARED_DIR}${capi_python_sanitize}")
# The one CSV quoter (src/core/csv_text.hpp) and the CSV files that use it.
slface_catch_test(csv_text)
add_dependencies(test_csv_text slface_cli)
# Functions of at most about 80 lines (an allow-list for files being reshaped), with a self-test.
add_test(NAME function_length COMMAND ${SLFACE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_function_length.py --self-test ${PROJECT_SOURCE_DIR})
# The one still-image face finder (slface/face/still_faces.hpp).
slface_catch_test(still_faces)

# What is seen of the face (issue 11): the Occlusion vocabulary, the VisibilityModel on real
# video, covered elements unknown, flagged poses kept out of the whole-video analysis.
slface_catch_test(visibility)
# Issue 11 material (slface-synth track --motion farturn, slface-synth hands, eval-occlusion).
if(TARGET test_synth)
  add_dependencies(test_synth slface_synth)
endif()
if(TARGET slface_synth_core)
  slface_catch_test(synth_hands)
  target_link_libraries(test_synth_hands PRIVATE slface_synth_core)
  slface_catch_test(eval_occlusion)
  add_dependencies(test_eval_occlusion slface_cli slface_synth)
endif()

# Issue 11: far turns through the tracker and the profile detector, on rendered heads.
if(TARGET slface_synth_core)
  slface_catch_test(far_turn)
  target_link_libraries(test_far_turn PRIVATE slface_synth_core)
endif()

# A real one-node Slurm cluster (Debian's slurmctld, slurmd and munge, installed by the test when
# missing; tests/slurm/README.md): the harness's self-test, then `slface batch --slurm-script`
# run as a 4-task job array. One at a time (RESOURCE_LOCK): apt-get takes one lock.
add_test(NAME slurm_selftest COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/selftest.sh)
add_test(NAME slurm_batch COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/batch_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${SLFACE_MEDIA_DIR})
set_tests_properties(slurm_selftest slurm_batch PROPERTIES TIMEOUT 900 RESOURCE_LOCK slurm)

# Issue 13: ELAN's Recognizer mode, ELAN's side played as its source has it (the descriptor
# parsed, the parameters written, the lines read, the outputs loaded) against slface annotate.
slface_catch_test(elan_recognizer)
target_link_libraries(test_elan_recognizer PRIVATE pugixml::pugixml)
add_dependencies(test_elan_recognizer slface_cli)

# Issue 13: the OpenFace-compatible CSV and the .pose file, read back by readers written from
# their formats' rules; standard output and input.
slface_catch_test(openface_csv)
add_dependencies(test_openface_csv slface_cli)
slface_catch_test(pose_file)
add_dependencies(test_pose_file slface_cli)

# Issue 13: the Debian packages (debian/, scripts/deb.sh) built with dpkg-buildpackage, unpacked
# with dpkg -x into a scratch root, and run from there with the source and build trees hidden
# (tests/package/deb_test.sh). Both cores (PROCESSORS 2: it compiles the project), and the apt
# lock shared with the Slurm tests (RESOURCE_LOCK slurm: it may apt-get the build dependencies).
add_test(NAME package_deb
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/deb_test.sh ${PROJECT_SOURCE_DIR}
    ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_CURRENT_BINARY_DIR}/package_deb ${SLFACE_MEDIA_DIR})
set_tests_properties(package_deb PROPERTIES TIMEOUT 1800 PROCESSORS 2 RESOURCE_LOCK slurm)
