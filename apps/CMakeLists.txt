# Floor 4: the applications.
add_subdirectory(dualstage)
add_subdirectory(campaign)  # runs across threads or MPI ranks
add_subdirectory(design)    # the recipes of `kestrel design`
add_subdirectory(kestrel)
add_subdirectory(generated)
