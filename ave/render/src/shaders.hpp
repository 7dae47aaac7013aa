#pragma once
// GLSL 3.30 core sources of the renderer: ../shaders/ (one file per stage), embedded at build time
// by embed_shaders.cmake into the generated shader_sources.hpp, so the binary needs no files at
// run time. scene_renderer.cpp prepends "#version 330 core" and the #defines (MAX_PROJECTORS, BAKE).
//
// Attribute locations: 0 position (W, metres, float), 1 normal, 2 uv in metres along the surface,
// 3 colour (RGB: OSM colour; A: surface kind / 255), 4 building hash (uint), 5 atlas position
// (texel x, texel y, page), 6 bake position (W), 7 chart rectangle (x0, y0, x1, y1 texels), 8 bake atlas position
// (the triangle grown by a texel about its incentre, so texels its edges cut are painted too).
//
// depth.vert / depth.frag: linear depth along the optical axis (metres) of camera
// `u_camera_z_row` into an R32F target.
//
// sprite.vert: overlay sprites of constant size on screen: wide lines (a core context has no wide
// lines) and markers. Each vertex names a world point and an offset in pixels from where it
// projects: a_offset.z = 0: (x right, y up) pixels; 1: a_offset.x pixels along the screen normal
// of the segment from a_pos to a_other. Points are pulled towards the eye by u_bias_m +
// u_bias_fraction of their distance first (a pure depth bias: the pixel stays), so lines lying on
// the terrain win the depth test against it. Segments are clipped at the near plane (clip w = Z
// in C, >= u_near_m).
#include "shader_sources.hpp"  // shaders::world_vertex, world_fragment, depth_*, line_*, sprite_vertex
