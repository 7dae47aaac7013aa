# ave_world_osm: filled in by its module's author
