// The ray marcher of SEMANTICS.md, as reference_renderer.cpp's march(). Each render shader
// defines sample_at(p) and skip_box(p, lo, hi) before including this file.

bool in_box(vec3 p, ivec3 lo, ivec3 hi) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  return all(greaterThanEqual(i0, lo)) && all(lessThan(i1, hi));
}

vec3 point_at(vec3 o, vec3 d, float t) { return vec3(o.x + t * d.x, o.y + t * d.y, o.z + t * d.z); }

vec4 march(vec3 o, vec3 d, float j) {
  vec3 bg = P.background.rgb;
  float t0, t1;
  if (!clip_box(o, d, vec3(0.0), vec3(P.dims.xyz - 1), t0, t1)) return vec4(bg, 0.0);
  float h = P.march.x;
  vec3 to_eye = -d;
  vec3 c = vec3(0.0);
  float acc = 0.0;
  bool cull = (P.image.w & BT_FLAG_CULLING) != 0;
  for (int k = 0;; ++k) {
    float t = t0 + (float(k) + j) * h;
    if (t > t1) break;
    vec3 p = point_at(o, d, t);
    ivec3 blo, bhi;
    if (cull && skip_box(p, blo, bhi)) {
      int lo = k, hi = k + 1;
      while (t0 + (float(hi) + j) * h <= t1 && in_box(point_at(o, d, t0 + (float(hi) + j) * h), blo, bhi)) {
        lo = hi;
        hi = k + 2 * (hi - k);
      }
      while (hi - lo > 1) {
        int mid = lo + (hi - lo) / 2;
        float tm = t0 + (float(mid) + j) * h;
        if (tm <= t1 && in_box(point_at(o, d, tm), blo, bhi)) lo = mid;
        else hi = mid;
      }
      k = lo;
      continue;
    }
    float v = sample_at(p);
    vec4 tf = tf_lookup(v);
    if (!(tf.a > 0.0)) continue;
    float a = correct_opacity(tf.a, h);
    vec3 rgb = tf.rgb;
    if (kShading) {
      vec3 g = vec3(0.5 * (sample_at(p + vec3(1, 0, 0)) - sample_at(p - vec3(1, 0, 0))),
                    0.5 * (sample_at(p + vec3(0, 1, 0)) - sample_at(p - vec3(0, 1, 0))),
                    0.5 * (sample_at(p + vec3(0, 0, 1)) - sample_at(p - vec3(0, 0, 1))));
      rgb = shade(rgb, g, to_eye);
    }
    float w = (1.0 - acc) * a;
    c += w * rgb;
    acc += w;
    if (acc >= P.march.y) break;
  }
  float rest = 1.0 - acc;
  return vec4(c.r + rest * bg.r, c.g + rest * bg.g, c.b + rest * bg.b, acc);
}

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= P.image.x || px.y >= P.image.y) return;
  vec3 o, d;
  camera_ray(px.x, px.y, o, d);
  pixels[px.y * P.image.x + px.x] = march(o, d, jitter(px.x, px.y, uint(P.stream.y)));
}
