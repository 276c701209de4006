add_executable(slface_cli
  main.cpp
  args.cpp
  cmd_pose.cpp
  cmd_annotate.cpp
  annotate_job.cpp
  batch.cpp
  cmd_batch.cpp
  outputs.cpp
  cmd_bench.cpp
  cmd_check_eaf.cpp
  cmd_pose_training.cpp
  cmd_landmarks.cpp
  cmd_states.cpp
  cmd_occlusion.cpp
  cmd_recognize.cpp)
set_target_properties(slface_cli PROPERTIES OUTPUT_NAME slface)
target_link_libraries(slface_cli PRIVATE slface::slface pugixml::pugixml opencv_imgcodecs opencv_videoio opencv_imgproc)
slface_warnings(slface_cli)
if(SLFACE_INSTALL)
  set_target_properties(slface_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
  install(TARGETS slface_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
include(SlfaceDocs)  # slface.1 and the bash completion, from slface's --help

# Development aid for labelling video by eye: contact sheets of face crops (data/annotations).
add_executable(slface_sheet contact_sheet.cpp)
set_target_properties(slface_sheet PROPERTIES OUTPUT_NAME slface-sheet)
target_link_libraries(slface_sheet PRIVATE slface::slface opencv_imgcodecs opencv_videoio opencv_imgproc)
slface_warnings(slface_sheet)
