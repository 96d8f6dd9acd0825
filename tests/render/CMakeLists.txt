file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(render SOURCES ${t} DEPS flowput::render flowput::sim flowput::io flowput::perception)
find_program(FLOWPUT_XVFB Xvfb)
if(FLOWPUT_XVFB)
  # The window backend is tested on a virtual X server when one is installed (xvfb).
  target_compile_definitions(test_render PRIVATE FLOWPUT_XVFB="${FLOWPUT_XVFB}")
endif()
