# ave_geo
