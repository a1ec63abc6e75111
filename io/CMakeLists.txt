# File formats and the file system: image loading with limits, SVG, JSON,
# atomic writes. Depends on engine only; the models never include io/.
add_library(parsimony_io STATIC
  constraints.cc
  dpp_format.cc
  dpp_residual.cc
  file_util.cc
  image.cc
  image_codecs.cc
  image_metrics.cc
  json_report.cc
  svg.cc
)
add_library(parsimony::io ALIAS parsimony_io)
target_include_directories(parsimony_io PUBLIC ${PARSIMONY_ROOT})
target_link_libraries(parsimony_io PUBLIC
  parsimony::engine
  ${OpenCV_LIBS}
  PNG::PNG
  JPEG::JPEG
  nlohmann_json::nlohmann_json
)
