# The installed tree is relocatable and never reads the source or build tree:
#  1. installs the build into a scratch prefix and checks that no installed binary holds an
#     absolute path into the source tree, the build tree, the install prefix, or any absolute
#     .../slface/models folder (debug sections aside: nothing reads them at run time);
#  2. moves the installed tree elsewhere and runs its `slface pose` (pnp and svr) on a photo
#     and `slface annotate` on 30 frames of a clip, without SLFACE_MODELS_DIR: same poses as the
#     build tree, an .eaf with the head-pose and state tiers that passes `slface check-eaf`;
#  3. its pkg-config file gives the moved paths; a C program built with them makes an analyzer
#     through the C ABI (the default models);
#  4. SLFACE_MODELS_DIR overrides the installed models (a broken copy is reported by its path;
#     a good copy is used when the installed ones are gone);
#  5. with the installed models gone, `slface pose`, `slface annotate` and the C ABI fail with
#     an error that names the folder they looked in.
#   cmake -DSOURCE_DIR=... -DBUILD_DIR=... -DWORK_DIR=... -DMEDIA_DIR=... -P run_relocation_test.cmake
cmake_minimum_required(VERSION 3.16)
file(REMOVE_RECURSE "${WORK_DIR}")
set(staging "${WORK_DIR}/staging")
set(moved "${WORK_DIR}/elsewhere/prefix")
set(photo /usr/lib/python3/dist-packages/skimage/data/astronaut.png)
set(clip "${MEDIA_DIR}/franck.mp4")
foreach(f "${photo}" "${clip}")
  if(NOT EXISTS "${f}")
    message(FATAL_ERROR "missing test input ${f} (scripts/setup.sh installs and fetches it)")
  endif()
endforeach()
load_cache("${BUILD_DIR}" READ_WITH_PREFIX cache_
  SLFACE_SANITIZE SLFACE_ASAN_RUNTIME CMAKE_OBJCOPY CMAKE_C_COMPILER CMAKE_INSTALL_LIBDIR CMAKE_INSTALL_DATADIR
  CMAKE_INSTALL_DATAROOTDIR CMAKE_INSTALL_BINDIR CMAKE_INSTALL_PREFIX)
if(NOT cache_CMAKE_INSTALL_DATADIR)  # GNUInstallDirs: empty in the cache = DATAROOTDIR
  set(cache_CMAKE_INSTALL_DATADIR "${cache_CMAKE_INSTALL_DATAROOTDIR}")
endif()

# run(<expect: 0 | fail> <command...>): runs without SLFACE_MODELS_DIR (unless the command sets
# it through `cmake -E env`); sets out / err in the caller.
function(run expect)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=SLFACE_MODELS_DIR ${ARGN}
    RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
  if(expect STREQUAL "0" AND NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${o}\n${e}")
  elseif(expect STREQUAL "fail" AND rc EQUAL 0)
    message(FATAL_ERROR "succeeded, expected a failure: ${ARGN}\n${o}\n${e}")
  endif()
  set(out "${o}" PARENT_SCOPE)
  set(err "${e}" PARENT_SCOPE)
endfunction()

function(expect_in text what)
  string(FIND "${text}" "${what}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "expected '${what}' in:\n${text}")
  endif()
endfunction()

function(regex_escape out text)
  string(REGEX REPLACE "([][+.*()^$?|\\\\{}])" "\\\\\\1" escaped "${text}")
  set(${out} "${escaped}" PARENT_SCOPE)
endfunction()

# ------------------------------------------------------------------ 1. install, no absolute paths
run(0 ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${staging}")
set(forbidden "")
foreach(dir "${SOURCE_DIR}" "${BUILD_DIR}" "${staging}" "${cache_CMAKE_INSTALL_PREFIX}")
  get_filename_component(real "${dir}" REALPATH)
  foreach(d "${dir}" "${real}")
    if(NOT d STREQUAL "/" AND NOT d STREQUAL "/usr")
      regex_escape(e "${d}/")
      list(APPEND forbidden "${e}")
    endif()
  endforeach()
endforeach()
list(APPEND forbidden "^/.*slface/models")
list(REMOVE_DUPLICATES forbidden)
string(REPLACE ";" "|" forbidden "${forbidden}")

file(GLOB binaries "${staging}/${cache_CMAKE_INSTALL_LIBDIR}/libslface*.so.*.*"
                   "${staging}/${cache_CMAKE_INSTALL_BINDIR}/slface")
list(LENGTH binaries n)
if(n LESS 3)
  message(FATAL_ERROR "expected libslface, libslface_c and slface in ${staging}, found: ${binaries}")
endif()
if(NOT cache_CMAKE_OBJCOPY)
  set(cache_CMAKE_OBJCOPY objcopy)
endif()
file(MAKE_DIRECTORY "${WORK_DIR}/stripped")
foreach(b IN LISTS binaries)
  get_filename_component(name "${b}" NAME)
  run(0 ${cache_CMAKE_OBJCOPY} --strip-debug "${b}" "${WORK_DIR}/stripped/${name}")
  file(STRINGS "${WORK_DIR}/stripped/${name}" hits REGEX "${forbidden}")
  if(hits)
    message(FATAL_ERROR "${b} holds absolute paths that break a moved install (${forbidden}):\n${hits}")
  endif()
endforeach()
file(GLOB cmake_files "${staging}/${cache_CMAKE_INSTALL_LIBDIR}/cmake/slface/*.cmake"
                      "${staging}/${cache_CMAKE_INSTALL_LIBDIR}/pkgconfig/slface.pc")
foreach(f IN LISTS cmake_files)
  file(STRINGS "${f}" hits REGEX "${forbidden}")
  if(hits)
    message(FATAL_ERROR "${f} holds absolute paths of the install or build:\n${hits}")
  endif()
endforeach()
message(STATUS "no absolute source, build or install path in: ${binaries} ${cmake_files}")

# ------------------------------------------------------------------ 2. moved, its own models
get_filename_component(parent "${moved}" DIRECTORY)
file(MAKE_DIRECTORY "${parent}")
file(RENAME "${staging}" "${moved}")
set(slface "${moved}/${cache_CMAKE_INSTALL_BINDIR}/slface")
set(models "${moved}/${cache_CMAKE_INSTALL_DATADIR}/slface/models")
if(NOT EXISTS "${models}/mean_face_68.txt" OR NOT EXISTS "${models}/states.txt")
  message(FATAL_ERROR "the models were not installed in ${models}")
endif()

run(0 "${BUILD_DIR}/bin/slface" pose --csv "${photo}")
set(reference "${out}")
if(NOT reference MATCHES "/astronaut\\.png,0,[0-9.]+,[0-9.]+,[0-9.]+,[0-9.]+,-?[0-9.]+,-?[0-9.]+,-?[0-9.]+\n")
  message(FATAL_ERROR "the build tree's slface pose found no face:\n${reference}")
endif()
run(0 "${slface}" pose --csv "${photo}")
if(NOT out STREQUAL reference)
  message(FATAL_ERROR "the moved install's pose differs from the build tree's:\n${out}\nvs\n${reference}")
endif()
message(STATUS "moved install, slface pose: ${out}")
run(0 "${slface}" pose --csv --pose svr "${photo}")
if(NOT out MATCHES "/astronaut\\.png,0,")
  message(FATAL_ERROR "the moved install's SVR pose found no face:\n${out}")
endif()

set(eaf "${WORK_DIR}/out/franck.eaf")
file(MAKE_DIRECTORY "${WORK_DIR}/out")
run(0 "${slface}" annotate "${clip}" --max-frames 30 -o "${eaf}" --quiet)
file(READ "${eaf}" text)
foreach(tier HeadYaw HeadPitch HeadRoll Eyebrows Eyes MouthVertical)
  expect_in("${text}" "TIER_ID=\"${tier}\"")
endforeach()
if(NOT EXISTS "${WORK_DIR}/out/franck_timeseries.csv")
  message(FATAL_ERROR "annotate wrote no franck_timeseries.csv")
endif()
run(0 "${slface}" check-eaf "${eaf}")
message(STATUS "moved install, slface annotate: ${eaf} with state tiers, check-eaf: ${out}")

# ------------------------------------------------------------------ 3. pkg-config and the C ABI
set(ENV{PKG_CONFIG_PATH} "${moved}/${cache_CMAKE_INSTALL_LIBDIR}/pkgconfig")
find_program(PKG_CONFIG pkg-config REQUIRED)
run(0 ${PKG_CONFIG} --cflags --libs slface)
string(STRIP "${out}" flags)
expect_in("${flags}" "${moved}/")
separate_arguments(flags UNIX_COMMAND "${flags}")
set(cc "${cache_CMAKE_C_COMPILER}")
if(NOT cc)
  set(cc cc)
endif()
set(sanitize "")
if(cache_SLFACE_SANITIZE)
  set(sanitize -fsanitize=address,undefined)
endif()
run(0 ${cc} -std=c99 -Wall -Wextra -pedantic -Werror ${sanitize} "${SOURCE_DIR}/tests/consumer/models_c.c" ${flags}
    "-Wl,-rpath,${moved}/${cache_CMAKE_INSTALL_LIBDIR}" -o "${WORK_DIR}/models_c")
run(0 "${WORK_DIR}/models_c")
message(STATUS "moved install, C ABI: ${out}")

# ------------------------------------------------------------------ 4. SLFACE_MODELS_DIR overrides
file(MAKE_DIRECTORY "${WORK_DIR}/override-bad")
file(COPY "${models}/" DESTINATION "${WORK_DIR}/override-bad")
file(WRITE "${WORK_DIR}/override-bad/mean_face_68.txt" "not a mean face\n")
run(fail ${CMAKE_COMMAND} -E env "SLFACE_MODELS_DIR=${WORK_DIR}/override-bad" "${slface}" pose --csv "${photo}")
expect_in("${err}" "${WORK_DIR}/override-bad/mean_face_68.txt")
message(STATUS "a broken SLFACE_MODELS_DIR is used and reported: ${err}")

# ------------------------------------------------------------------ 5. the installed models gone
file(RENAME "${models}" "${WORK_DIR}/override-good")
run(fail "${slface}" pose --csv "${photo}")
expect_in("${err}" "looked in ${models}")
expect_in("${err}" "SLFACE_MODELS_DIR")
message(STATUS "no models, slface pose: ${err}")
run(fail "${slface}" annotate "${clip}" --max-frames 30 -o "${WORK_DIR}/out/none.eaf" --quiet)
expect_in("${err}" "looked in ${models}")
if(EXISTS "${WORK_DIR}/out/none.eaf")
  message(FATAL_ERROR "annotate without models wrote ${WORK_DIR}/out/none.eaf")
endif()
run(0 "${WORK_DIR}/models_c" "looked in ${models}")
message(STATUS "no models, C ABI: ${out}")

run(0 ${CMAKE_COMMAND} -E env "SLFACE_MODELS_DIR=${WORK_DIR}/override-good" "${slface}" pose --csv "${photo}")
if(NOT out STREQUAL reference)
  message(FATAL_ERROR "with SLFACE_MODELS_DIR the pose differs from the build tree's:\n${out}\nvs\n${reference}")
endif()
message(STATUS "SLFACE_MODELS_DIR=${WORK_DIR}/override-good: same poses")
