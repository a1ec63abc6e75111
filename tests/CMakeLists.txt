# One test executable per source file; labels: unit (< 1 s), integration
# (a few seconds, real files or processes), quality (slow result checks on
# small generated inputs) and cluster (a Slurm cluster started for the test;
# needs root). `ctest -L unit` runs the quick ones alone.

add_library(parsimony_test_support STATIC
  support/cliparts.cc
  support/drawings.cc
  support/networks.cc
  support/photos.cc
  support/test_main.cc
)
target_include_directories(parsimony_test_support PUBLIC ${PARSIMONY_ROOT})
target_link_libraries(parsimony_test_support PUBLIC
  parsimony::engine parsimony::io ${OpenCV_LIBS} GTest::gtest glog::glog)
target_compile_definitions(parsimony_test_support PUBLIC
  PARSIMONY_RSVG_CONVERT="${RSVG_CONVERT}"
  PARSIMONY_BINARY_DIR="${CMAKE_BINARY_DIR}")

# parsimony_add_test(NAME <name> SOURCE <file> LABEL <label> [LIBS ...] [TIMEOUT s])
function(parsimony_add_test)
  cmake_parse_arguments(T "" "NAME;SOURCE;LABEL;TIMEOUT" "LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCE})
  target_link_libraries(${T_NAME} PRIVATE parsimony_test_support ${T_LIBS})
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${T_NAME} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT})
endfunction()

parsimony_add_test(NAME networks_test SOURCE support/networks_test.cc LABEL unit)

add_executable(parsimony_make_examples support/make_examples.cc)
target_link_libraries(parsimony_make_examples PRIVATE parsimony_test_support)
add_executable(parsimony_image_tool support/image_tools.cc)
target_link_libraries(parsimony_image_tool PRIVATE parsimony_test_support)
add_executable(parsimony_make_network support/make_network.cc)
target_link_libraries(parsimony_make_network PRIVATE parsimony_test_support)
add_executable(parsimony_make_drawing support/make_drawing.cc)
target_link_libraries(parsimony_make_drawing PRIVATE parsimony_test_support)

add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(models)
add_subdirectory(scheduler)
add_subdirectory(cluster)
