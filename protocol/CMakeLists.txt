add_subdirectory(brick)
