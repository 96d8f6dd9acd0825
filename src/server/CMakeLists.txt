# server: the running system (threads, event bus) and the gRPC API of proto/flowput/v1.
#
# The C++ code of the API is generated at build time by protoc and grpc_cpp_plugin into
# build/src/server/proto/flowput/v1/ and compiled into flowput_proto; only .cpp files of
# flowput_server and flowput_client include it (it is heavy). The Python code of the same proto
# is generated into build/python/ (python/flowput_client.py imports it) when Debian's
# python3-grpc-tools is there.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_program(FLOWPUT_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
message(STATUS "FlowPut: protobuf ${Protobuf_VERSION}, gRPC ${gRPC_VERSION}: building the server")

set(proto_dir ${PROJECT_SOURCE_DIR}/proto)
file(GLOB protos CONFIGURE_DEPENDS ${proto_dir}/flowput/v1/*.proto)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/proto)
set(gen_sources)
foreach(proto ${protos})
  get_filename_component(stem ${proto} NAME_WE)
  set(out ${gen_dir}/flowput/v1/${stem})
  add_custom_command(
    OUTPUT ${out}.pb.cc ${out}.pb.h ${out}.grpc.pb.cc ${out}.grpc.pb.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
    COMMAND protobuf::protoc -I${proto_dir} --cpp_out=${gen_dir} --grpc_out=${gen_dir}
            --plugin=protoc-gen-grpc=${FLOWPUT_GRPC_CPP_PLUGIN} ${proto}
    DEPENDS ${proto} protobuf::protoc
    COMMENT "protoc: flowput/v1/${stem}.proto (C++)"
    VERBATIM)
  list(APPEND gen_sources ${out}.pb.cc ${out}.grpc.pb.cc)
endforeach()
add_library(flowput_proto STATIC ${gen_sources})
add_library(flowput::proto ALIAS flowput_proto)
target_include_directories(flowput_proto SYSTEM PUBLIC ${gen_dir})
target_link_libraries(flowput_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)

file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER sources EXCLUDE REGEX ".*/client\\.cpp$")

# TUIO 1.1 output (OSC over UDP) through Debian's liblo (liblo-dev): on when it is found.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBLO QUIET IMPORTED_TARGET GLOBAL liblo)
endif()
option(FLOWPUT_WITH_TUIO "TUIO output of flowput serve (needs liblo)" ${LIBLO_FOUND})
if(FLOWPUT_WITH_TUIO AND NOT LIBLO_FOUND)
  message(FATAL_ERROR "FLOWPUT_WITH_TUIO is on but liblo was not found (apt-get install liblo-dev)")
endif()
if(NOT FLOWPUT_WITH_TUIO)
  list(FILTER sources EXCLUDE REGEX ".*/tuio_output\\.cpp$")
  message(STATUS "FlowPut: no liblo (liblo-dev): flowput serve without --tuio")
else()
  message(STATUS "FlowPut: liblo ${LIBLO_VERSION}: TUIO output (flowput serve --tuio)")
endif()

flowput_module(server SOURCES ${sources}
  PUBLIC_DEPS flowput::core flowput::sensor flowput::perception flowput::touch flowput::surface flowput::layout flowput::render
  PRIVATE_DEPS flowput::proto flowput::io nlohmann_json::nlohmann_json yaml-cpp Threads::Threads opencv_imgcodecs opencv_imgproc opencv_videoio)
if(FLOWPUT_WITH_TUIO)
  target_link_libraries(flowput_server PRIVATE PkgConfig::LIBLO)
  target_compile_definitions(flowput_server PUBLIC FLOWPUT_HAVE_TUIO=1)
endif()

# The client library: plain C++ in its header, gRPC inside.
# (It shares the server's value types and message conversions, so it links flowput_server; a
# program that only talks to a server pulls none of the pipeline's code from it.)
flowput_module(client SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/client.cpp
  PUBLIC_DEPS flowput::server
  PRIVATE_DEPS flowput::proto opencv_imgcodecs)

# examples/: programs written against the client library.
if(EXISTS ${PROJECT_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/examples ${CMAKE_BINARY_DIR}/examples)
endif()

# Python: the same proto through Debian's grpc_tools (python3-grpc-tools) into build/python.
find_program(FLOWPUT_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT FLOWPUT_PYTHON3)
  find_program(FLOWPUT_PYTHON3 python3)
endif()
set(FLOWPUT_PYTHON_OK OFF)
if(FLOWPUT_PYTHON3)
  execute_process(COMMAND ${FLOWPUT_PYTHON3} -c "import grpc, grpc_tools.protoc" RESULT_VARIABLE py_rc OUTPUT_QUIET ERROR_QUIET)
  if(py_rc EQUAL 0)
    set(FLOWPUT_PYTHON_OK ON)
  endif()
endif()
set(FLOWPUT_PYTHON_OK ${FLOWPUT_PYTHON_OK} CACHE INTERNAL "")
set(FLOWPUT_PYTHON3 ${FLOWPUT_PYTHON3} CACHE INTERNAL "")
if(FLOWPUT_PYTHON_OK)
  set(py_dir ${CMAKE_BINARY_DIR}/python)
  set(py_out)
  foreach(proto ${protos})
    get_filename_component(stem ${proto} NAME_WE)
    list(APPEND py_out ${py_dir}/flowput/v1/${stem}_pb2.py ${py_dir}/flowput/v1/${stem}_pb2_grpc.py)
  endforeach()
  add_custom_command(
    OUTPUT ${py_out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${py_dir}
    COMMAND ${FLOWPUT_PYTHON3} -m grpc_tools.protoc -I${proto_dir} --python_out=${py_dir} --grpc_python_out=${py_dir} ${protos}
    COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/python/flowput_client.py ${PROJECT_SOURCE_DIR}/python/client_example.py ${py_dir}/
    DEPENDS ${protos} ${PROJECT_SOURCE_DIR}/python/flowput_client.py ${PROJECT_SOURCE_DIR}/python/client_example.py
    COMMENT "grpc_tools.protoc: flowput/v1/*.proto (Python) into ${py_dir}"
    VERBATIM)
  add_custom_target(flowput_python ALL DEPENDS ${py_out})
  message(STATUS "FlowPut: Python client from ${FLOWPUT_PYTHON3} into ${py_dir}")
else()
  message(STATUS "FlowPut: no python3 with grpc_tools (python3-grpc-tools): the Python client is not generated")
endif()
