add_executable(scan_bench scan_bench.cpp)
target_link_libraries(scan_bench PRIVATE flowput::perception flowput::sim flowput::io opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(scan_bench PRIVATE FLOWPUT_SHARED_DATA_DIR="${FLOWPUT_SHARED_DATA_DIR}" FLOWPUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
flowput_warnings(scan_bench)
