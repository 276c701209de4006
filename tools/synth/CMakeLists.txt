# slface-synth: rendered 3D heads at known angles (ground truth for head pose; issue 3).
# Included from the top level with add_subdirectory(tools/synth).
find_package(assimp REQUIRED)   # Debian libassimp-dev: imported target assimp::assimp
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)

add_library(slface_synth_core STATIC heads.cpp render.cpp motion.cpp hands.cpp synth.hpp hands.hpp)
target_compile_features(slface_synth_core PUBLIC cxx_std_17)
target_include_directories(slface_synth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slface_synth_core
  PUBLIC  opencv_core opencv_imgproc
  PRIVATE assimp::assimp opencv_imgcodecs)

add_executable(slface_synth main.cpp hands_cmd.cpp hands_cmd.hpp)
set_target_properties(slface_synth PROPERTIES OUTPUT_NAME slface-synth)
target_link_libraries(slface_synth PRIVATE slface_synth_core slface::slface opencv_imgcodecs opencv_videoio)

if(COMMAND slface_warnings)
  slface_warnings(slface_synth_core)
  slface_warnings(slface_synth)
endif()
