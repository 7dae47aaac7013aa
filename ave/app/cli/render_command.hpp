#pragma once
// `ave render`: one image of a world, headless (EGL offscreen, Mesa llvmpipe where there is no GPU).
//   ave render --world W.aveworld [--db DB] (--camera lat,lon,alt,yaw,pitch,roll,hfov | --from-frame ID)
//              --out FILE.png [--size WxH] [--style osm|facades|plain] [--frusta] [--no-projectors]
//   --camera      latitude, longitude (degrees, WGS84), altitude (metres above sea level = W z),
//                 yaw (degrees clockwise from true north), pitch (positive up), roll (clockwise seen
//                 from behind), horizontal field of view (degrees)
//   --from-frame  the pose and intrinsics of a posed frame of --db; the image height follows --size's
//                 width with the frame's aspect ratio
//   --db          every posed frame of the store with an image is a projector (unless --no-projectors)
//   --size        default 1280x720; --style default osm (lit OSM colours)
//   --no-baked    do not draw the store's baked textures (drawn by default with --db)
// `ave bake --world W.aveworld --db DB [--world-name N] [--at-ns T]`: paints the store's posed
// photos (taken at or before T) onto the surfaces, oldest first, on top of what was baked before,
// and saves the textures with the store (surface_textures).
// Exit codes: 0; 2 bad command line; 3 (ExitCode::bad_input) when the world, the store, a frame or
// an image cannot be used; 4 (ExitCode::output_failed) when the PNG cannot be written; 1 when no
// OpenGL context can be created.
#include <CLI/CLI.hpp>

namespace ave::app::cli {
void register_render_command(CLI::App& app);
}
