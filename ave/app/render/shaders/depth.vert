layout(location = 0) in vec3 a_pos;
uniform mat4 u_clip_from_world;
uniform vec4 u_camera_z_row;
out float v_z;
invariant gl_Position;
void main() {
  v_z = dot(u_camera_z_row.xyz, a_pos) + u_camera_z_row.w;
  gl_Position = u_clip_from_world * vec4(a_pos, 1.0);
}
