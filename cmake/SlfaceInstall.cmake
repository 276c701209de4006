include(CMakePackageConfigHelpers)

set(SLFACE_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/slface")
set_target_properties(slface_core slface_io slface_views slface_research slface_c PROPERTIES INSTALL_RPATH "$ORIGIN")

install(TARGETS slface slface_core slface_io slface_views slface_research slface_c EXPORT slfaceTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/slface DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES capi/include/slface/slface.h "${PROJECT_BINARY_DIR}/generated/include/slface/version.h"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/slface)
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/slface/models
  FILES_MATCHING PATTERN "*.txt" PATTERN "*.md")
# The ELAN extension folder (a local recognizer's CMDI descriptor and help, issue 13): copy it
# into ELAN's extensions/ folder to see slface in ELAN's Recognizers tab.
if(EXISTS "${PROJECT_SOURCE_DIR}/tools/elan-recognizer")
  install(DIRECTORY tools/elan-recognizer/ DESTINATION ${CMAKE_INSTALL_DATADIR}/slface/elan-recognizer
    USE_SOURCE_PERMISSIONS)
endif()

install(EXPORT slfaceTargets NAMESPACE slface:: DESTINATION ${SLFACE_CMAKE_DIR})
configure_package_config_file(cmake/slfaceConfig.cmake.in
  "${PROJECT_BINARY_DIR}/slfaceConfig.cmake" INSTALL_DESTINATION ${SLFACE_CMAKE_DIR})
write_basic_package_version_file("${PROJECT_BINARY_DIR}/slfaceConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${PROJECT_BINARY_DIR}/slfaceConfig.cmake" "${PROJECT_BINARY_DIR}/slfaceConfigVersion.cmake"
  DESTINATION ${SLFACE_CMAKE_DIR})

# A relocatable .pc: the prefix is found from the .pc file's own folder.
file(RELATIVE_PATH SLFACE_PC_UP "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" SLFACE_PC_UP "${SLFACE_PC_UP}")
configure_file(cmake/slface.pc.in "${PROJECT_BINARY_DIR}/slface.pc" @ONLY)
install(FILES "${PROJECT_BINARY_DIR}/slface.pc" DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
