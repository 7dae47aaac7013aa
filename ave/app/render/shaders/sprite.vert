layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_other;
layout(location = 2) in vec3 a_offset;
layout(location = 3) in vec4 a_colour;
uniform mat4 u_clip_from_world;
uniform vec3 u_eye;
uniform vec2 u_viewport_px;
uniform float u_bias_m;
uniform float u_bias_fraction;
uniform float u_near_m;
out vec4 v_colour;

vec4 biased_clip(vec3 p) {
  vec3 to_eye = u_eye - p;
  float d = length(to_eye);
  vec3 q = d > 1e-4 ? p + to_eye * (min(0.5 * d, u_bias_m + u_bias_fraction * d) / d) : p;
  return u_clip_from_world * vec4(q, 1.0);
}

void main() {
  v_colour = a_colour;
  vec4 c = biased_clip(a_pos);
  vec2 px_to_clip = 2.0 / u_viewport_px;
  if (a_offset.z < 0.5) {
    if (c.w < u_near_m) {
      gl_Position = vec4(0.0, 0.0, 2.0, 1.0);  // behind the eye: clipped away
      return;
    }
    c.xy += a_offset.xy * px_to_clip * c.w;
    gl_Position = c;
    return;
  }
  vec4 o = biased_clip(a_other);
  if (c.w < u_near_m && o.w < u_near_m) {
    gl_Position = vec4(0.0, 0.0, 2.0, 1.0);
    return;
  }
  if (c.w < u_near_m) c = mix(c, o, (u_near_m - c.w) / (o.w - c.w));
  if (o.w < u_near_m) o = mix(o, c, (u_near_m - o.w) / (c.w - o.w));
  vec2 sa = c.xy / c.w / px_to_clip;
  vec2 sb = o.xy / o.w / px_to_clip;
  vec2 dir = sb - sa;
  dir = length(dir) > 1e-6 ? normalize(dir) : vec2(1.0, 0.0);
  vec2 n = vec2(-dir.y, dir.x);
  c.xy += n * a_offset.x * px_to_clip * c.w;
  gl_Position = c;
}
