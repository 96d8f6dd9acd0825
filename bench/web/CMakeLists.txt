# web_bench (scripts/bench.d/93-web.sh): event → browser callback with ten pages open, and the
# inspector's redraw rate, in Debian's headless Chromium driven over the DevTools protocol (the
# client of tests/web/ compiled in here).
if(TARGET flowput_web)
  find_package(Boost 1.74 REQUIRED)
  add_executable(web_bench web_bench.cpp ${PROJECT_SOURCE_DIR}/tests/web/ws_client.cpp ${PROJECT_SOURCE_DIR}/tests/web/cdp.cpp)
  target_include_directories(web_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/web)
  target_link_libraries(web_bench PRIVATE flowput::web flowput::server flowput::sensor flowput::sim flowput::io Boost::boost nlohmann_json::nlohmann_json Threads::Threads)
  target_compile_definitions(web_bench PRIVATE FLOWPUT_WEB_BUILD_DIR="${FLOWPUT_WEB_BUILD_DIR}")
  add_dependencies(web_bench flowput_web_files)
  flowput_warnings(web_bench)
endif()
