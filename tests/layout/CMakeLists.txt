file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# slide_test runs bench/layout/slide.cpp, the experiment of layout_bench's `slide` section;
# sight_test moves objects in its maps with the bench's map_edit.cpp.
flowput_test(layout SOURCES ${t} ${PROJECT_SOURCE_DIR}/bench/layout/slide.cpp ${PROJECT_SOURCE_DIR}/bench/layout/map_edit.cpp
             DEPS flowput::layout flowput::surface flowput::perception flowput::sim flowput::io opencv_core opencv_imgproc)
target_include_directories(test_layout PRIVATE ${PROJECT_SOURCE_DIR}/bench/layout)
