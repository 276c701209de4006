# The man page (slface.1) and the bash completion of the slface command line, generated from
# the built program's own help (`slface help`, `slface help COMMAND`) by scripts/slface-docs.py,
# so that they say what --help says. Included from tools/CMakeLists.txt after slface_cli.
# Outputs: build/doc/slface.1 and build/doc/slface.bash-completion; installed (SLFACE_INSTALL)
# to MANDIR/man1/slface.1 and DATADIR/bash-completion/completions/slface.
find_package(Python3 COMPONENTS Interpreter)
include(CMakeDependentOption)
cmake_dependent_option(SLFACE_BUILD_DOCS "Generate slface's man page and bash completion from its --help"
  ON "Python3_Interpreter_FOUND" OFF)
if(NOT SLFACE_BUILD_DOCS)
  return()
endif()

set(SLFACE_DOC_DIR "${PROJECT_BINARY_DIR}/doc")
set(SLFACE_MAN_PAGE "${SLFACE_DOC_DIR}/slface.1")
set(SLFACE_COMPLETION "${SLFACE_DOC_DIR}/slface.bash-completion")
add_custom_command(OUTPUT "${SLFACE_MAN_PAGE}" "${SLFACE_COMPLETION}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${SLFACE_DOC_DIR}"
  # (A sanitizer build's slface runs here too: its leak check has no say in the docs.)
  COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
          ${Python3_EXECUTABLE} "${PROJECT_SOURCE_DIR}/scripts/slface-docs.py" --slface $<TARGET_FILE:slface_cli>
          --man "${SLFACE_MAN_PAGE}" --completion "${SLFACE_COMPLETION}"
  DEPENDS slface_cli "${PROJECT_SOURCE_DIR}/scripts/slface-docs.py"
  COMMENT "Generating slface.1 and the bash completion from slface --help"
  VERBATIM)
add_custom_target(slface_docs ALL DEPENDS "${SLFACE_MAN_PAGE}" "${SLFACE_COMPLETION}")

if(SLFACE_INSTALL)
  install(FILES "${SLFACE_MAN_PAGE}" DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  install(FILES "${SLFACE_COMPLETION}" DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
    RENAME slface)
endif()
