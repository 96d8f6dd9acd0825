file(GLOB core_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cpp)
flowput_test(core SOURCES ${core_tests} DEPS flowput::core opencv_core opencv_calib3d)

file(GLOB io_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*_test.cpp)
list(FILTER io_tests EXCLUDE REGEX ".*/pcd_.*_test\\.cpp$")
# REAL_DATA: the tests that read ../shared/data (label real_data; flowput_test in cmake/flowput.cmake).
flowput_test(io SOURCES ${io_tests} DEPS flowput::io opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json
             REAL_DATA "ImageIoRealData.*:MeshIoRealModels.*:SurfaceSampling.RealModelSamplesLieOnIt")

if(FLOWPUT_HAVE_PCD)
  file(GLOB pcd_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/pcd_*_test.cpp)
  flowput_test(io_pcd SOURCES ${pcd_tests} DEPS flowput::io_pcd REAL_DATA "PcdRealData.*")
endif()

file(GLOB sim_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cpp)
flowput_test(sim SOURCES ${sim_tests} DEPS flowput::sim flowput::io opencv_core opencv_imgcodecs)

file(GLOB perception_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/perception/*_test.cpp)
flowput_test(perception SOURCES ${perception_tests} DEPS flowput::perception flowput::sim flowput::io
             REAL_DATA "Preprocess.RealScenes*:TablePlane.RealScenes*:RealBunny.*:RealData.*:RealRecognition.*")
if(TARGET flowput_io_pcd)
  target_link_libraries(test_perception PRIVATE flowput::io_pcd)
  target_compile_definitions(test_perception PRIVATE FLOWPUT_HAVE_PCD=1)
endif()

# Modules from touch on: each test folder has its own CMakeLists.txt (one test executable per
# module, flowput_test), so that modules land independently.
foreach(module touch surface layout calibration render apps sensor server web cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
