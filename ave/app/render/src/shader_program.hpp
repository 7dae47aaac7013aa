#pragma once
// Shader program building: GLSL compiled and linked into programs, and the renderer's programs
// built from the embedded sources (ave/app/render/shaders/, one file per stage, turned into the
// generated shader_sources.hpp by embed_shaders.cmake at build time; no files are read at run
// time). Each stage is compiled as "#version 330 core\n", the program's #define lines, then the
// file's text; the defines are MAX_PROJECTORS (world, bake) and BAKE (bake).
//
// The shaders' interface:
// - world.vert / world.frag (programs world and bake): attribute locations 0 position (W, metres,
//   float), 1 normal, 2 uv in metres along the surface, 3 colour (RGB: OSM colour; A: surface
//   kind / 255), 4 building hash (uint), 5 atlas position (texel x, texel y, page), 6 bake
//   position (W), 7 chart rectangle (x0, y0, x1, y1 texels), 8 bake atlas position (the triangle
//   grown by a texel about its incentre, so texels its edges cut are painted too). Samplers on
//   the units below; uniform block "Projectors" (std140, ProjectorSlots) at binding 0. World
//   writes colour; bake writes colour (location 0) and the source index (location 1, R32I).
// - depth.vert / depth.frag: linear depth along the optical axis (metres) of camera
//   `u_camera_z_row` into an R32F target; gl_Position is invariant and computed as world.vert
//   computes it, so the main pass's depth pre-pass matches bit for bit.
// - line.vert / line.frag: coloured GL lines (1 px).
// - sprite.vert (+ line.frag): overlay sprites of constant size on screen, wide lines (a core
//   context has no wide lines) and markers. Each vertex names a world point and an offset in
//   pixels from where it projects: a_offset.z = 0: (x right, y up) pixels; 1: a_offset.x pixels
//   along the screen normal of the segment from a_pos to a_other. Points are pulled towards the
//   eye by u_bias_m + u_bias_fraction of their distance first (a pure depth bias: the pixel
//   stays), so lines lying on the terrain win the depth test against it. Segments are clipped at
//   the near plane (clip w = Z in C, >= u_near_m).
//
// Ownership: gl::Program handles (move-only RAII). GL: build, use and destroy on the thread whose
// context is current.
#include "gl_objects.hpp"

#include <string>

namespace ave::app::render::detail {

// Texture units of the world and bake programs' samplers.
inline constexpr GLint unit_images = 0;        // u_images: projector images (RGBA8 array)
inline constexpr GLint unit_depths = 1;        // u_depths: projector depth maps (R32F array)
inline constexpr GLint unit_baked_colour = 2;  // u_baked_colour: baked pages (RGBA8 array)
inline constexpr GLint unit_baked_index = 3;   // u_baked_index: baked source indices (R32I array)
inline constexpr GLuint projector_block_binding = 0;  // uniform block "Projectors"

// Compiles `vs` and `fs`, each after "#version 330 core\n" and `prefix`, and links them. Throws
// RenderError with the driver's log, naming the stage "<name>.vert" or "<name>.frag".
gl::Program link_program(const std::string& name, const std::string& prefix, const char* vs, const char* fs);

// The renderer's programs, with the world and bake programs' samplers and block bound to the
// units and binding above. Throws RenderError (compile or link error, or a GL error).
struct ScenePrograms {
  explicit ScenePrograms(int max_projectors);  // sizes the shaders' projector arrays

  gl::Program world;    // the main pass: surfaces, projectors, baked textures
  gl::Program bake;     // the world's shaders with BAKE: surfaces rasterised into atlas pages
  gl::Program depth;    // linear depth: projector depth maps, the depth pre-pass, render_depth_m
  gl::Program lines;    // 1 px lines: frusta, thin overlay lines
  gl::Program sprites;  // wide overlay lines and markers
};

// Unbinds what the world and bake programs read (the four units, then the block binding) and
// leaves unit 0 active.
void unbind_world_inputs();

} // namespace ave::app::render::detail
