# The models (sketch, clipart, dpp) are added here as they land, each under
# models/<name>/ with its sources listed in this target. Until the first one
# lands the target only carries the dependencies every model shares.
add_library(parsimony_models INTERFACE)
add_library(parsimony::models ALIAS parsimony_models)
target_link_libraries(parsimony_models INTERFACE parsimony::engine ${OpenCV_LIBS})
