# ave_world_mesh: filled in by its module's author
