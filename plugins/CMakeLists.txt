# Example run-time factor plugins: separate shared libraries loaded with
# dlopen from a pipeline's `plugins:` list; fmc-svil does not link them.
add_subdirectory(altitude_factor)
