# Layers, bottom to top (each depends only on those above it in this list):
#   core -> cl -> io -> imgproc
add_subdirectory(core)
add_subdirectory(cl)
add_subdirectory(io)
add_subdirectory(imgproc)
