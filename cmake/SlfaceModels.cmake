# Where libslface finds its models: <folder of libslface.so>/${SLFACE_MODELS_RELATIVE_DIR}
# (src/core/paths.cpp), e.g. ../share/slface/models, the install layout's path from
# CMAKE_INSTALL_LIBDIR to CMAKE_INSTALL_DATADIR/slface/models. Nothing absolute is compiled in,
# so an installed tree can be moved, and the source tree is never read at run time.
#
# The build tree gets a copy of models/ at the same place relative to its own library
# (build/share/slface/models beside build/lib), so that programs run from the build tree find
# the models by the same rule. A copy rather than a link: a moved build tree keeps working.
file(RELATIVE_PATH SLFACE_MODELS_RELATIVE_DIR "${CMAKE_INSTALL_FULL_LIBDIR}"
     "${CMAKE_INSTALL_FULL_DATADIR}/slface/models")

if(CMAKE_LIBRARY_OUTPUT_DIRECTORY)
  set(_slface_lib_out "${CMAKE_LIBRARY_OUTPUT_DIRECTORY}")
else()
  set(_slface_lib_out "${CMAKE_CURRENT_BINARY_DIR}")
endif()
get_filename_component(SLFACE_BUILD_MODELS_DIR "${_slface_lib_out}/${SLFACE_MODELS_RELATIVE_DIR}" ABSOLUTE)
file(RELATIVE_PATH _slface_rel "${PROJECT_BINARY_DIR}" "${SLFACE_BUILD_MODELS_DIR}")
if(_slface_rel MATCHES "^\\.\\./")
  message(WARNING "libslface: the models' place relative to the library (${SLFACE_MODELS_RELATIVE_DIR}) "
                  "lies outside the build tree (${SLFACE_BUILD_MODELS_DIR}); programs run from the "
                  "build tree need SLFACE_MODELS_DIR")
endif()

# The same files as the install rule (cmake/SlfaceInstall.cmake): *.txt and *.md.
file(GLOB_RECURSE _slface_models RELATIVE "${PROJECT_SOURCE_DIR}/models" CONFIGURE_DEPENDS
     "${PROJECT_SOURCE_DIR}/models/*.txt" "${PROJECT_SOURCE_DIR}/models/*.md")
set(_slface_model_copies "")
foreach(model IN LISTS _slface_models)
  add_custom_command(OUTPUT "${SLFACE_BUILD_MODELS_DIR}/${model}"
    COMMAND ${CMAKE_COMMAND} -E copy "${PROJECT_SOURCE_DIR}/models/${model}" "${SLFACE_BUILD_MODELS_DIR}/${model}"
    DEPENDS "${PROJECT_SOURCE_DIR}/models/${model}"
    COMMENT "Copying models/${model} to the build tree"
    VERBATIM)
  list(APPEND _slface_model_copies "${SLFACE_BUILD_MODELS_DIR}/${model}")
endforeach()
add_custom_target(slface_models ALL DEPENDS ${_slface_model_copies})
