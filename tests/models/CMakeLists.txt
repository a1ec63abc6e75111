add_subdirectory(sketch)
add_subdirectory(dpp)
