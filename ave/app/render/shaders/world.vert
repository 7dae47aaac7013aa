layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec4 a_colour;
layout(location = 4) in uint a_hash;
layout(location = 5) in vec3 a_atlas;
layout(location = 6) in vec3 a_bake_pos;
layout(location = 7) in vec4 a_chart;
layout(location = 8) in vec2 a_bake_atlas;

uniform mat4 u_clip_from_world;
uniform float u_page_size;
invariant gl_Position;  // the same as the depth pre-pass (depth_vertex), bit for bit
uniform int u_page;

out vec3 v_pos;
out vec3 v_normal;
out vec2 v_uv;
out vec3 v_colour;
out vec3 v_atlas;
flat out uint v_hash;
flat out int v_kind;
flat out vec4 v_chart;

void main() {
  v_normal = a_normal;
  v_uv = a_uv;
  v_colour = a_colour.rgb;
  v_kind = int(a_colour.a * 255.0 + 0.5);
  v_hash = a_hash;
  v_atlas = a_atlas;
  v_chart = a_chart;
#ifdef BAKE
  // Atlas space: the (slightly grown) triangle at its chart, on page u_page only.
  v_pos = a_bake_pos;
  if (int(a_atlas.z + 0.5) == u_page)
    gl_Position = vec4(a_bake_atlas / u_page_size * 2.0 - 1.0, 0.0, 1.0);
  else
    gl_Position = vec4(4.0, 4.0, 4.0, 1.0);  // clipped away
#else
  v_pos = a_pos;
  gl_Position = u_clip_from_world * vec4(a_pos, 1.0);
#endif
}
