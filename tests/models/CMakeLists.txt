add_subdirectory(sketch)
