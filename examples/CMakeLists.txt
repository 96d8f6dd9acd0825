# Examples written against the FlowPut API (built with the server module).
add_executable(client_example client_example.cpp)
target_link_libraries(client_example PRIVATE flowput::client)
flowput_warnings(client_example)
