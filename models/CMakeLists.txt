# One folder per model; each model's sources are listed here. Models see
# images as cv::Mat and return engine geometry: no files, no threads.
add_library(parsimony_models STATIC
  clipart/clipart.cc
  clipart/finalize.cc
  clipart/layer.cc
  clipart/polish.cc
  clipart/search.cc
  clipart/segmentation.cc
  dpp/compression.cc
  dpp/compression_run.cc
  dpp/compression_steps.cc
  dpp/curves.cc
  dpp/contour.cc
  dpp/contour_refine.cc
  dpp/image_stats.cc
  dpp/lines.cc
  dpp/process.cc
  dpp/point_set.cc
  dpp/process_kernels.cc
  sketch/dots.cc
  sketch/ends.cc
  sketch/explore.cc
  sketch/finalize.cc
  sketch/fit.cc
  sketch/graph.cc
  sketch/hypergraph.cc
  sketch/ink_window.cc
  sketch/prune.cc
  sketch/skeleton.cc
  sketch/thinning.cc
  sketch/sketch.cc
)
add_library(parsimony::models ALIAS parsimony_models)
target_include_directories(parsimony_models PUBLIC ${PARSIMONY_ROOT})
target_link_libraries(parsimony_models PUBLIC
  parsimony::engine ${OpenCV_LIBS} Ceres::ceres CGAL::CGAL)
target_link_libraries(parsimony_models PRIVATE PkgConfig::FLANN parsimony_potrace)  # dpp/contour.cc: nearest scribbled colour
