# mega-sim: the real firmware ELF in simavr against the reservoir model.
add_subdirectory(model)
