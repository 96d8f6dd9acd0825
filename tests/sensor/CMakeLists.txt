file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(sensor SOURCES ${t} DEPS flowput::sensor flowput::sim flowput::io)
