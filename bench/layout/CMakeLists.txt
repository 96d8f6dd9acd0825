add_executable(layout_bench layout_bench.cpp map_edit.cpp sim_maps.cpp slide.cpp user_view.cpp)
target_link_libraries(layout_bench PRIVATE flowput::layout flowput::surface flowput::perception flowput::sim flowput::io opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(layout_bench PRIVATE FLOWPUT_SHARED_DATA_DIR="${FLOWPUT_SHARED_DATA_DIR}" FLOWPUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
flowput_warnings(layout_bench)
