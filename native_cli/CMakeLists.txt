# The `icomp` command: one source file per command, compiled together (all_commands.cpp), a shared
# dispatcher in main.cpp, and the one translation unit compiling tinygltf (gltf_implementation.cpp).
add_executable(icomp_cli main.cpp all_commands.cpp gltf_implementation.cpp)
set_target_properties(icomp_cli PROPERTIES OUTPUT_NAME icomp)
target_link_libraries(icomp_cli PRIVATE icomp::icomp icomp_build_flags)
