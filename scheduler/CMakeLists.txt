# The scheduler library: threads, batches, journals, shards, flags and
# progress. It does not know the models.
add_library(parsimony_scheduler STATIC
  batch.cc
  flags.cc
  parallel.cc
  progress.cc
  tiles.cc
)
add_library(parsimony::scheduler ALIAS parsimony_scheduler)
target_link_libraries(parsimony_scheduler PUBLIC
  parsimony::engine parsimony::io OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json ${OpenCV_LIBS})

# The CLI wires models to command names; only it links parsimony::models.
add_library(parsimony_cli STATIC
  check_command.cc
  clipart_command.cc
  cli.cc
  commands.cc
  dpp_command.cc
  dpp_decompress_command.cc
  dpp_contour_command.cc
  dpp_lines_command.cc
  dpp_sketch_command.cc
  dpp_sizing.cc
  dpp_tiled.cc
  dpp_lines_tiled.cc
  report_command.cc
  sketch_command.cc
  sketch_tiled.cc
)
target_link_libraries(parsimony_cli PUBLIC parsimony::scheduler parsimony::models)
target_compile_definitions(parsimony_cli PRIVATE PARSIMONY_VERSION="${PROJECT_VERSION}")

add_executable(parsimony main.cc)
target_link_libraries(parsimony PRIVATE parsimony_cli)
