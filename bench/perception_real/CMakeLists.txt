# Perception on real captures (shared/data): needs the PCD reader (io_pcd, i.e. PCL's pcl_io).
if(TARGET flowput_io_pcd)
  add_executable(mosd_bench mosd_bench.cpp)
  target_link_libraries(mosd_bench PRIVATE flowput::perception flowput::io flowput::io_pcd)
  target_compile_definitions(mosd_bench PRIVATE FLOWPUT_SHARED_DATA_DIR="${FLOWPUT_SHARED_DATA_DIR}")
  flowput_warnings(mosd_bench)
endif()
