# layout: element placement on the table map (§5.2). Pure computation: values in, result structs out.
# NLopt: Debian's libnlopt-cxx-dev ships NLoptConfig.cmake (target NLopt::nlopt, the C API we use).
find_package(NLopt REQUIRED CONFIG GLOBAL)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
flowput_module(layout SOURCES ${sources} PUBLIC_DEPS flowput::core opencv_core PRIVATE_DEPS NLopt::nlopt opencv_imgproc)
