file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(layout SOURCES ${t} DEPS flowput::layout opencv_core opencv_imgproc)
