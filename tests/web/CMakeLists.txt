# tests/web: the web endpoint (flowput serve --http) over a Beast client, and in a headless
# Chromium driven over the DevTools protocol (skipped with one line when chromium is absent).
find_package(Boost 1.74 REQUIRED)
file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
flowput_test(web SOURCES ${t} DEPS flowput::web flowput::server flowput::client flowput::proto flowput::sensor flowput::sim flowput::io
             Boost::boost nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
target_compile_definitions(test_web PRIVATE FLOWPUT_WEB_BUILD_DIR="${FLOWPUT_WEB_BUILD_DIR}" FLOWPUT_TEST_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}"
                           FLOWPUT_BINARY="$<TARGET_FILE:flowput>")
add_dependencies(test_web flowput_web_files flowput)  # FlowputServeHttpServesTheInspector runs the real command
