# The GL-free world model, one library per job:
#   model   value types shared by all (geometry, building shape, the built world)
#   osm     OSM PBF/XML/Overpass JSON -> building and building:part footprints with tags
#   shape   Simple 3D Buildings tags -> BuildingShape (heights, roof, colours)
#   mesh    polygon repair and triangulation (GEOS); walls and roofs as closed meshes
#   terrain DEM (GDAL) -> terrain grid in the world frame, heights, terrain mesh
#   files   binary glTF 2.0 and the viewer's compact cache
#   synth   a synthetic town (OSM XML + GeoTIFF DEM) with known answers, for the demo and tests
#   camera  pinhole intrinsics with radial distortion, poses T_W_C, people's yaw/pitch/roll
#   build   the staged `world build` pipeline with its statistics
add_subdirectory(model)
add_subdirectory(osm)
add_subdirectory(shape)
add_subdirectory(mesh)
add_subdirectory(terrain)
add_subdirectory(files)
add_subdirectory(synth)
add_subdirectory(camera)
add_subdirectory(raycast)
add_subdirectory(build)
