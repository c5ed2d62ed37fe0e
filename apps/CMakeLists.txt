# Floor 4: the applications.
add_subdirectory(dualstage)
add_subdirectory(kestrel)
add_subdirectory(generated)
