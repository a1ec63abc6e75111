add_library(parsimony_engine STATIC
  chain.cc
  cooling.cc
  geometry.cc
  rng.cc
  status.cc
  summary.cc
  tempering.cc
  tree_search.cc
)
add_library(parsimony::engine ALIAS parsimony_engine)
target_include_directories(parsimony_engine PUBLIC ${PARSIMONY_ROOT})
target_link_libraries(parsimony_engine PUBLIC Eigen3::Eigen glog::glog)
