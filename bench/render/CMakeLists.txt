# The renderer's benchmarks: frame time headless (software GL here) and texture misalignment on
# moving objects with and without latency prediction.
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE flowput::render flowput::sim flowput::io benchmark::benchmark)
flowput_warnings(render_bench)
add_executable(latency_bench latency_bench.cpp)
target_link_libraries(latency_bench PRIVATE flowput::render flowput::perception flowput::sim flowput::io)
flowput_warnings(latency_bench)
