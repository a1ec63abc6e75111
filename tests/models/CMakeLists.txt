add_subdirectory(clipart)
add_subdirectory(sketch)
add_subdirectory(dpp)
