file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(sensor SOURCES ${t} DEPS flowput::sensor flowput::sim flowput::io)
# extending_source_test.cpp runs perception on docs/EXTENDING.md's example source.
target_link_libraries(test_sensor PRIVATE flowput::perception)
