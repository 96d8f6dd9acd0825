# The apps module (src/apps: the in-process app classes and the demo loop).
file(GLOB t CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
flowput_test(apps SOURCES ${t} DEPS flowput::apps flowput::sim flowput::io opencv_core opencv_imgproc)

# The paper's two applications (python/apps: §6.1's photo browser, §6.2's car configurator)
# end to end against `flowput serve --source sim:...` (apps_test.py starts both as subprocesses).
# Registered only with a python3 that has grpc_tools (the generated Python client) and the server.
if(FLOWPUT_PYTHON_OK AND TARGET flowput_server)
  foreach(app PhotoBrowserTest CarConfiguratorTest)
    add_test(NAME apps_${app} COMMAND ${FLOWPUT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/apps_test.py -v ${app})
    set_tests_properties(apps_${app} PROPERTIES TIMEOUT 180 LABELS apps
      ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;FLOWPUT_BIN=$<TARGET_FILE:flowput>;PYTHONPATH=${CMAKE_BINARY_DIR}/python;FLOWPUT_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endforeach()
endif()

# docs/EXTENDING.md's Python app (docs/examples/extending/tap_counter.py) against the server.
if(FLOWPUT_PYTHON_OK AND TARGET flowput_server)
  add_test(NAME apps_ExtendingTapCounterTest COMMAND ${FLOWPUT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/extending_app_test.py -v TapCounterTest)
  set_tests_properties(apps_ExtendingTapCounterTest PROPERTIES TIMEOUT 180 LABELS apps
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;FLOWPUT_BIN=$<TARGET_FILE:flowput>;PYTHONPATH=${CMAKE_BINARY_DIR}/python;FLOWPUT_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
