# ave_world_terrain: filled in by its module's author
