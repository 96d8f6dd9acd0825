add_executable(calibration_bench calibration_bench.cpp)
target_link_libraries(calibration_bench PRIVATE flowput::calibration flowput::calibration_sim flowput::sim flowput::io opencv_core)
target_compile_definitions(calibration_bench PRIVATE FLOWPUT_SHARED_DATA_DIR="${FLOWPUT_SHARED_DATA_DIR}" FLOWPUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
flowput_warnings(calibration_bench)
