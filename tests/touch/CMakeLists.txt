file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(touch SOURCES ${t} DEPS flowput::touch flowput::sim flowput::io)
