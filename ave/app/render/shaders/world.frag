in vec3 v_pos;
in vec3 v_normal;
in vec2 v_uv;
in vec3 v_colour;
in vec3 v_atlas;
flat in uint v_hash;
flat in int v_kind;
flat in vec4 v_chart;

// One projector, std140: 8 vec4 (see ProjectorBlock in scene_renderer.cpp).
struct ProjectorData {
  vec4 rot0, rot1, rot2;  // rows of [R_C_W | t_C_W]: p_C = (dot(rot0.xyz, p) + rot0.w, ...)
  vec4 centre;            // xyz: camera centre in W; w: image layer
  vec4 intr;              // fx/w, fy/h, cx/w, cy/h of the uploaded image (uv units)
  vec4 dist;              // k1, k2, weight (recency), opacity
  vec4 ext;               // x_min, x_max, y_min, y_max of the depth map (undistorted x/z, y/z)
  vec4 scale;             // image uv scale (w/W, h/H in its layer), depth uv scale; 
};
layout(std140) uniform Projectors {
  ProjectorData u_p[MAX_PROJECTORS];
  vec4 u_misc[MAX_PROJECTORS];  // x: fx of the uploaded image in pixels, y: depth texel size (x/z units)
};

uniform int u_projector_count;
uniform sampler2DArray u_images;
uniform sampler2DArray u_depths;
uniform sampler2DArray u_baked_colour;
uniform isampler2DArray u_baked_index;
uniform bool u_use_baked;
uniform int u_style;       // 0 osm colours, 1 procedural facades, 2 plain
uniform bool u_lighting;
uniform float u_angle_power;
uniform float u_resolution_power;
uniform int u_source_index;  // bake: the source index written with each painted texel
uniform vec2 u_image_half_texel;  // half a texel of the image array's layers, in uv units
uniform int u_max_per_fragment;   // stop after this many projectors contributed (newest first)

layout(location = 0) out vec4 o_colour;
#ifdef BAKE
layout(location = 1) out int o_source;
#endif

const float TAU = 6.28318530718;

float hash01(uint h, uint salt) {
  uint x = h ^ (salt * 0x9E3779B9u);
  x ^= x >> 16; x *= 0x7feb352du; x ^= x >> 15; x *= 0x846ca68bu; x ^= x >> 16;
  return float(x) * (1.0 / 4294967296.0);
}

// A soft box pulse on a unit period: 0 outside [a, b], 1 inside, edges `s` wide.
float pulse(float f, float a, float b, float s) {
  return smoothstep(a - s, a + s, f) * (1.0 - smoothstep(b - s, b + s, f));
}

// The synthetic camera's surfaces. Every feature is at least about a metre across and every
// transition is a smoothstep or a sinusoid over a few decimetres: a photo of it resampled at
// another scale or angle loses little, so projection errors stand out against it.
vec3 procedural(vec3 p, vec3 n, vec2 uv, uint h, int kind) {
  if (kind == 2) {  // ground: two-tone soft tiles of 12 m, with a long diagonal wave
    float a = 0.5 + 0.5 * sin(p.x * TAU / 12.0) * sin(p.y * TAU / 12.0);
    float b = 0.5 + 0.5 * sin((p.x + 0.7 * p.y) * TAU / 37.0);
    vec3 grass = vec3(0.36, 0.52, 0.30), sand = vec3(0.70, 0.64, 0.48);
    return mix(grass, sand, smoothstep(0.25, 0.75, a)) * (0.82 + 0.18 * b);
  }
  if (kind == 1) {  // roof: a tinted colour with soft stripes 3 m apart
    vec3 roof = mix(vec3(0.55, 0.25, 0.20), vec3(0.30, 0.33, 0.40), hash01(h, 7u));
    float s = 0.5 + 0.5 * sin(uv.x * TAU / 3.0 + TAU * hash01(h, 8u));
    return roof * (0.80 + 0.30 * s);
  }
  // Walls: a facade colour per building, floors of ~3 m with a soft band, windows ~1.3 x 1.4 m.
  vec3 light = vec3(0.92, 0.86, 0.72), warm = vec3(0.85, 0.55, 0.40), cool = vec3(0.62, 0.72, 0.80);
  float c1 = hash01(h, 1u), c2 = hash01(h, 2u);
  vec3 facade = mix(mix(light, warm, c1), cool, c2 * 0.6);
  float floor_h = 3.0 + 0.5 * hash01(h, 3u);
  float spacing = 2.6 + 0.9 * hash01(h, 4u);
  float fy = fract(uv.y / floor_h);
  float fx = fract(uv.x / spacing);
  float win = pulse(fx, 0.27, 0.73, 0.07) * pulse(fy, 0.33, 0.80, 0.06);
  vec3 glass = mix(vec3(0.16, 0.22, 0.32), vec3(0.30, 0.36, 0.42), hash01(h, 5u));
  float band = 0.93 + 0.07 * cos(TAU * fy);
  return mix(facade * band, glass, win);
}

vec3 base_colour() {
  if (u_style == 1) return procedural(v_pos, v_normal, v_uv, v_hash, v_kind);
  if (u_style == 2) return vec3(0.8, 0.8, 0.8);
  return v_colour;
}

vec3 project_position(int i, vec3 p) {
  return vec3(dot(u_p[i].rot0.xyz, p) + u_p[i].rot0.w, dot(u_p[i].rot1.xyz, p) + u_p[i].rot1.w,
              dot(u_p[i].rot2.xyz, p) + u_p[i].rot2.w);
}

// The cheap part of the projector test, no texture fetch: in front, inside the depth map's
// frustum, facing the projector.
bool may_see(int i, vec3 p, vec3 n) {
  vec3 pc = project_position(i, p);
  if (pc.z <= 1e-3) return false;
  vec2 xu = pc.xy / pc.z;
  vec4 e = u_p[i].ext;
  if (xu.x < e.x || xu.x > e.y || xu.y < e.z || xu.y > e.w) return false;
  return dot(n, u_p[i].centre.xyz - p) > 0.0;
}

// Projector i at world point p with unit normal n: whether it sees p; if so its colour (with
// alpha), the cosine of the viewing angle, pixels per metre and a border feather.
bool sample_projector(int i, vec3 p, vec3 n, out vec4 colour, out float cos_angle, out float ppm, out float feather) {
  colour = vec4(0.0); cos_angle = 0.0; ppm = 0.0; feather = 0.0;
  vec3 pc = project_position(i, p);
  if (pc.z <= 1e-3) return false;                       // behind the camera
  vec2 xu = pc.xy / pc.z;
  vec4 e = u_p[i].ext;
  if (xu.x < e.x || xu.x > e.y || xu.y < e.z || xu.y > e.w) return false;  // outside (also no fold-over)
  vec3 to_cam = u_p[i].centre.xyz - p;
  float dist = length(to_cam);
  cos_angle = dot(n, to_cam) / max(dist, 1e-6);
  if (cos_angle <= 0.0) return false;                   // back projection
  float r2 = dot(xu, xu);
  vec2 xd = xu * (1.0 + u_p[i].dist.x * r2 + u_p[i].dist.y * r2 * r2);
  vec2 uv = vec2(u_p[i].intr.x * xd.x + u_p[i].intr.z, u_p[i].intr.y * xd.y + u_p[i].intr.w);
  if (uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0) return false;  // outside the image
  float layer = u_p[i].centre.w;
  vec2 duv = vec2((xu.x - e.x) / (e.y - e.x), 1.0 - (xu.y - e.z) / (e.w - e.z)) * u_p[i].scale.zw;
  float stored = texture(u_depths, vec3(duv, layer)).r;
  // Slope-scaled bias: within one depth texel the surface's depth changes by about
  // z * texel * tan(angle); plus a constant and a relative term for float precision.
  float tan_angle = sqrt(max(1.0 - cos_angle * cos_angle, 0.0)) / max(cos_angle, 0.1);
  float bias = 0.03 + pc.z * (1e-4 + 1.5 * u_misc[i].y * tan_angle);
  if (pc.z > stored + bias) return false;               // occluded (walls, terrain)
  // Clamped half a texel inside the image's part of its layer, so bilinear filtering never
  // reaches the unused rest of the layer.
  vec2 half_texel = u_image_half_texel;
  vec2 tuv = clamp(uv * u_p[i].scale.xy, half_texel, u_p[i].scale.xy - half_texel);
  colour = texture(u_images, vec3(tuv, layer));
  ppm = u_misc[i].x * cos_angle / max(dist, 1e-6);
  float border = min(min(uv.x, 1.0 - uv.x), min(uv.y, 1.0 - uv.y));
  feather = max(smoothstep(0.0, 0.03, border), 1e-3);
  return true;
}

void main() {
  vec3 n = normalize(v_normal);
#ifdef BAKE
  if (gl_FragCoord.x < v_chart.x || gl_FragCoord.y < v_chart.y || gl_FragCoord.x > v_chart.z ||
      gl_FragCoord.y > v_chart.w)
    discard;
  vec4 c; float ca, ppm, feather;
  if (!sample_projector(0, v_pos, n, c, ca, ppm, feather)) discard;
  float a = c.a * u_p[0].dist.w;
  if (a <= 0.0) discard;
  o_colour = vec4(c.rgb, a);
  o_source = u_source_index;
#else
  vec3 base = base_colour();
  bool baked = false;
  if (u_use_baked) {
    ivec3 t = ivec3(ivec2(floor(v_atlas.xy)), int(v_atlas.z + 0.5));
    if (texelFetch(u_baked_index, t, 0).r >= 0) {
      base = texelFetch(u_baked_colour, t, 0).rgb;
      baked = true;
    }
  }
  if (u_lighting && !baked) {
    const vec3 sun = normalize(vec3(0.35, -0.55, 0.76));
    base *= 0.5 + 0.5 * max(dot(n, sun), 0.0);
  }
  // One pass over the projectors, no per-fragment arrays. The resolution term is relative to the
  // best projector at this point; since the weights are normalised, dividing them all by
  // best^power changes nothing, so the sums are kept relative to the best seen so far and rescaled
  // when a better one turns up (the streaming-softmax trick: exact, and never overflows).
  vec3 sum = vec3(0.0);
  float wsum = 0.0;
  float best_ppm = 0.0;
  float keep = 1.0;  // product of (1 - alpha): the share of the base colour left
  int found = 0;
  // Why two loops: a software rasteriser (llvmpipe) runs shader branches as masked SIMD code, so
  // an early `continue` does not skip the texture fetches of the projectors a pixel is not in. The
  // cheap test builds a bit mask of candidates first; the loop over set bits then runs only as
  // often as the pixel group's largest candidate count, and the costly part only for candidates.
  for (int word = 0; word * 32 < u_projector_count && found < u_max_per_fragment; ++word) {
  int base_index = word * 32;
  int in_word = min(u_projector_count - base_index, 32);
  uint candidates = 0u;
  for (int b = 0; b < in_word; ++b)
    if (may_see(base_index + b, v_pos, n)) candidates |= 1u << uint(b);
  while (candidates != 0u && found < u_max_per_fragment) {
    uint lowest = candidates & (~candidates + 1u);
    candidates &= ~lowest;
    int i = base_index + int(log2(float(lowest)) + 0.5);  // exact for powers of two
    vec4 c; float ca, ppm, feather;
    if (!sample_projector(i, v_pos, n, c, ca, ppm, feather)) continue;
    float alpha = c.a * u_p[i].dist.w;
    if (alpha <= 0.0) continue;
    keep *= 1.0 - alpha;
    if (ppm > best_ppm) {
      float rescale = best_ppm > 0.0 ? pow(best_ppm / ppm, u_resolution_power) : 0.0;
      sum *= rescale;
      wsum *= rescale;
      best_ppm = ppm;
    }
    // pow() is exp2(log2()) per call; the default powers (2 and 1) are done by multiplication.
    float angle_w = u_angle_power == 2.0 ? ca * ca : pow(ca, u_angle_power);
    float rel = ppm / best_ppm;
    float res_w = u_resolution_power == 1.0 ? rel : pow(rel, u_resolution_power);
    float w = u_p[i].dist.z * alpha * feather * angle_w * res_w;
    sum += w * c.rgb;
    wsum += w;
    ++found;
  }
  }
  if (keep >= 1.0) {
    o_colour = vec4(base, 1.0);  // exactly the base colour where no projector sees the surface
    return;
  }
  vec3 projected = wsum > 0.0 ? sum / wsum : base;
  o_colour = vec4(mix(projected, base, keep), 1.0);
#endif
}
