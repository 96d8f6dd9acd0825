# libFuzzer targets, one per input FlowPut reads (fuzz/README.md). Built when FLOWPUT_BUILD_FUZZ is
# on, with clang (the `asan` preset: the whole tree compiled with AddressSanitizer, UBSan and
# -fsanitize=fuzzer-no-link, so the parsers' coverage guides the fuzzer). Each target is also a
# CTest case (label fuzz) that runs every file of its corpus fuzz/corpus/<name>/ once: a crash
# found once and added there stays a regression test.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FLOWPUT_BUILD_FUZZ needs clang (libFuzzer): cmake --preset asan")
endif()

function(flowput_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(fuzz_${name} ${ARG_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  flowput_warnings(fuzz_${name})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  add_test(NAME fuzz.${name}.corpus COMMAND fuzz_${name} -runs=0 -timeout=60 -rss_limit_mb=4096 ${corpus})
  set_tests_properties(fuzz.${name}.corpus PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

flowput_fuzzer(ply SOURCES fuzz_ply.cpp DEPS flowput::io)
flowput_fuzzer(stl SOURCES fuzz_stl.cpp DEPS flowput::io)
flowput_fuzzer(obj SOURCES fuzz_obj.cpp DEPS flowput::io)
if(TARGET flowput_io_pcd)
  flowput_fuzzer(pcd SOURCES fuzz_pcd.cpp DEPS flowput::io_pcd)
endif()
flowput_fuzzer(bop_scene SOURCES fuzz_bop_scene.cpp DEPS flowput::io opencv_core opencv_imgcodecs)
flowput_fuzzer(scenario SOURCES fuzz_scenario.cpp DEPS flowput::sim)
# The parsers below are compiled into their target from their own source file rather than linked
# from their module, whose library pulls in perception (a long sanitizer build for one parser).
set(src ${PROJECT_SOURCE_DIR}/src)
if(TARGET flowput_touch)
  flowput_fuzzer(regions SOURCES fuzz_regions.cpp ${src}/touch/touch_regions.cpp DEPS flowput::core nlohmann_json::nlohmann_json)
endif()
if(TARGET flowput_layout)
  flowput_fuzzer(elements SOURCES fuzz_elements.cpp ${src}/cli/cmd_layout_elements.cpp
                 DEPS flowput::layout flowput::io nlohmann_json::nlohmann_json)
endif()
if(TARGET flowput_calibration)
  flowput_fuzzer(calibration SOURCES fuzz_calibration.cpp ${src}/calibration/calibration_file.cpp DEPS flowput::core yaml-cpp)
endif()
if(TARGET flowput_server)
  # Header-only use of the modules ServerConfig gathers (their config structs): include paths only;
  # the viewers' seats and checks come from layout (sight.cpp), the touch section's checks from
  # touch (touch_contacts.cpp, touch_tracker.cpp: check_config).
  flowput_fuzzer(server_config SOURCES fuzz_server_config.cpp ${src}/server/server_config.cpp ${src}/server/tuio_config.cpp
                 DEPS flowput::core flowput::layout flowput::touch yaml-cpp opencv_core)
  target_include_directories(fuzz_server_config PRIVATE $<TARGET_PROPERTY:flowput_server,INTERFACE_INCLUDE_DIRECTORIES>)
  target_compile_definitions(fuzz_server_config PRIVATE $<TARGET_PROPERTY:flowput_server,INTERFACE_COMPILE_DEFINITIONS>)
endif()
# The two targets that link the whole server (its library pulls in every module under the
# sanitizers): on in `make fuzz` and the bench, off in CI's sanitizer run (scripts/sanitize without
# SANITIZE_SERVER=1), whose time does not hold the whole tree's sanitized build: docs/TRUST.md.
option(FLOWPUT_FUZZ_SERVER "Build fuzz_state_file and fuzz_grpc (they link the whole server)" OFF)
if(TARGET flowput_server AND FLOWPUT_FUZZ_SERVER)
  flowput_fuzzer(state_file SOURCES fuzz_state_file.cpp DEPS flowput::server)
  flowput_fuzzer(grpc SOURCES fuzz_grpc.cpp DEPS flowput::server flowput::proto flowput::sensor flowput::sim opencv_core opencv_imgcodecs)
endif()

# Every fuzz target at once (scripts/bench.d/95-fuzz.sh, make fuzz).
get_property(fuzz_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
add_custom_target(fuzzers DEPENDS ${fuzz_targets})
