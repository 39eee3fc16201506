add_executable(pdeface main.cpp rig_commands.cpp fit_commands.cpp)
target_compile_options(pdeface PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface PRIVATE pdeface_core pdeface_fit CLI11::CLI11)
