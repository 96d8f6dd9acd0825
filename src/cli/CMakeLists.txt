# The flowput command: main.cpp dispatches to the subcommands that register themselves
# (commands.hpp, FLOWPUT_COMMAND). A cmd_*.cpp for a module is compiled only when that module is
# built (its name says which: cmd_<module>*.cpp, or any other name for always).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(cli_modules)
foreach(module core io sim perception touch surface layout calibration render apps sensor server web)
  if(TARGET flowput_${module})
    list(APPEND cli_modules flowput::${module})
  else()
    list(FILTER sources EXCLUDE REGEX ".*/cmd_${module}[^/]*\\.cpp$")
  endif()
endforeach()
add_executable(flowput ${sources})
target_link_libraries(flowput PRIVATE ${cli_modules} nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio Threads::Threads)
target_compile_definitions(flowput PRIVATE FLOWPUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# flowput sim names the touch regions of its contact ground truth when touch is built.
if(TARGET flowput_touch)
  target_compile_definitions(flowput PRIVATE FLOWPUT_HAVE_TOUCH=1)
endif()
flowput_warnings(flowput)
# flowput recognize reads PCD scenes and models when the PCD adapter is built.
if(TARGET flowput_io_pcd)
  target_link_libraries(flowput PRIVATE flowput::io_pcd)
  target_compile_definitions(flowput PRIVATE FLOWPUT_HAVE_PCD=1)
endif()
# The live commands (calibrate --projector, record, doctor): the live calibration loop, the virtual
# hardware and the projector window.
target_link_libraries(flowput PRIVATE flowput::calibration_live)
