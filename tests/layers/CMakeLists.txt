# The folders' dependency order (README.md, Layout): every #include checked, in well under a second.
add_test(NAME layers COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P
                             ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake)
