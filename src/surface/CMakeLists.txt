# surface: the table map, the projectability map and its cache, the maximum-space layer.
# Pure computation (no threads, files or network): values in, result structs out.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
flowput_module(surface SOURCES ${sources} PUBLIC_DEPS flowput::core opencv_core opencv_imgproc)
