# One folder per core module, each with its own CMakeLists.txt registering its tests.
foreach(module base image color c_api runtime spectral geometry blend rig capture)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
