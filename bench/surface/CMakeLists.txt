add_executable(surface_bench surface_bench.cpp)
target_link_libraries(surface_bench PRIVATE flowput::surface flowput::sim flowput::io benchmark::benchmark opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(surface_bench PRIVATE FLOWPUT_SHARED_DATA_DIR="${FLOWPUT_SHARED_DATA_DIR}" FLOWPUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
flowput_warnings(surface_bench)
