# ave_world_shape
