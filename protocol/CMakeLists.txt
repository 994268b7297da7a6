add_subdirectory(brick)
add_subdirectory(display)
