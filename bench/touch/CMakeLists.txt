add_executable(touch_bench touch_bench.cpp)
target_link_libraries(touch_bench PRIVATE flowput::touch flowput::sim flowput::io)
target_compile_definitions(touch_bench PRIVATE FLOWPUT_SHARED_DATA_DIR="${FLOWPUT_SHARED_DATA_DIR}" FLOWPUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
flowput_warnings(touch_bench)
