# web: `flowput serve --http` — HTTP (static files) and a WebSocket JSON API with Boost.Beast
# (Debian's libboost-dev, header-only; only web_server.cpp includes it). The static files of
# web/ are copied into the build tree (build/web), where the server finds them by default.
find_package(Boost 1.74 REQUIRED)

file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
flowput_module(web SOURCES ${sources}
  PUBLIC_DEPS flowput::server flowput::io
  PRIVATE_DEPS flowput::proto Boost::boost nlohmann_json::nlohmann_json Threads::Threads opencv_imgcodecs opencv_imgproc)

set(FLOWPUT_WEB_BUILD_DIR ${CMAKE_BINARY_DIR}/web CACHE INTERNAL "")
file(GLOB_RECURSE web_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/*)
set(web_outputs)
foreach(f ${web_files})
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR}/web ${f})
  add_custom_command(OUTPUT ${FLOWPUT_WEB_BUILD_DIR}/${rel}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${FLOWPUT_WEB_BUILD_DIR}/${rel}
    DEPENDS ${f} VERBATIM)
  list(APPEND web_outputs ${FLOWPUT_WEB_BUILD_DIR}/${rel})
endforeach()
add_custom_target(flowput_web_files ALL DEPENDS ${web_outputs})
add_dependencies(flowput_web flowput_web_files)
target_compile_definitions(flowput_web PRIVATE FLOWPUT_WEB_DIR="${FLOWPUT_WEB_BUILD_DIR}")
target_compile_definitions(flowput_web PUBLIC FLOWPUT_HAVE_WEB=1)
