# rig/base and rig/math are added from the root (drivers and the simulator use them); the parts
# here sit on top of the drivers.
foreach(part IN ITEMS procedure records config api web session daemon cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
