file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(apps SOURCES ${t} DEPS flowput::apps flowput::sim flowput::io opencv_core opencv_imgproc)
