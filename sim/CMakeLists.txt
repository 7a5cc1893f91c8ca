# The simulated rig. Parts are added in dependency order; rig-sim itself is in app/.
foreach(part IN ITEMS world can table ins app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
