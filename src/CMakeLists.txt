# One library target per module folder; lower rows never include higher rows (docs/ARCHITECTURE.md).
# A module folder that does not exist yet is skipped, so modules land one at a time.
foreach(module core io sim perception touch surface layout calibration render apps sensor server web cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
