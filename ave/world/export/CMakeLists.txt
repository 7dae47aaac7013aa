# ave_world_export: filled in by its module's author
