// SPDX-License-Identifier: Apache-2.0
// The ray marcher of SEMANTICS.md, as reference_renderer.cpp's march(). Each render shader
// defines voxel_at(v), sample_at(p, corners) and skip_box(p, lo, hi) before including this file;
// with BT_RUNS also sample_cell(lo, hi), the box of the final cell the last sample's first corner
// was fetched from; and gradient_taps(p), called before gradient_at(p) fetches its taps.

// As rm::gradient (core/render_math.h): s(p +- e_a) from p's corners c and four more voxels
// each, with p's fraction. Written out axis by axis, every index a constant: as a loop over the
// axes, NIR left the bricktree shader's copy rolled (its fetches are larger than the dense
// shader's), and the arrays indexed by the axis went to per-lane loads from memory.
float gradient_diff(float plus[8], float minus[8], vec3 f) { return 0.5 * (trilinear(plus, f) - trilinear(minus, f)); }

vec3 gradient_at(vec3 p, float c[8], float v) {  // v: the sample at p, trilinear(c, p - floor(p))
  vec3 f = p - floor(p);
  if (kGradient == BT_GRADIENT_ANALYTIC) {  // as rm::gradient_analytic: the corners alone
    return vec3(lerp1(lerp1(c[1] - c[0], c[3] - c[2], f.y), lerp1(c[5] - c[4], c[7] - c[6], f.y), f.z),
                lerp1(lerp1(c[2] - c[0], c[3] - c[1], f.x), lerp1(c[6] - c[4], c[7] - c[5], f.x), f.z),
                lerp1(lerp1(c[4] - c[0], c[5] - c[1], f.x), lerp1(c[6] - c[2], c[7] - c[3], f.x), f.y));
  }
  gradient_taps(p);
  ivec3 i0, i1;
  corners(p, i0, i1);
  ivec3 lo = taps_lo(p), hi = taps_hi(p);
  // Corner i = x + 2y + 4z is floor(p) + (x, y, z); along axis a its neighbour beyond is the
  // voxel at hi[a], the one before at lo[a].
  float xp[8] = float[8](c[1], voxel_at(ivec3(hi.x, i0.y, i0.z)), c[3], voxel_at(ivec3(hi.x, i1.y, i0.z)),
                         c[5], voxel_at(ivec3(hi.x, i0.y, i1.z)), c[7], voxel_at(ivec3(hi.x, i1.y, i1.z)));
  float yp[8] = float[8](c[2], c[3], voxel_at(ivec3(i0.x, hi.y, i0.z)), voxel_at(ivec3(i1.x, hi.y, i0.z)),
                         c[6], c[7], voxel_at(ivec3(i0.x, hi.y, i1.z)), voxel_at(ivec3(i1.x, hi.y, i1.z)));
  float zp[8] = float[8](c[4], c[5], c[6], c[7], voxel_at(ivec3(i0.x, i0.y, hi.z)), voxel_at(ivec3(i1.x, i0.y, hi.z)),
                         voxel_at(ivec3(i0.x, i1.y, hi.z)), voxel_at(ivec3(i1.x, i1.y, hi.z)));
  if (kGradient == BT_GRADIENT_FORWARD) {  // as rm::gradient_forward
    return vec3(trilinear(xp, f) - v, trilinear(yp, f) - v, trilinear(zp, f) - v);
  }
  float xm[8] = float[8](voxel_at(ivec3(lo.x, i0.y, i0.z)), c[0], voxel_at(ivec3(lo.x, i1.y, i0.z)), c[2],
                         voxel_at(ivec3(lo.x, i0.y, i1.z)), c[4], voxel_at(ivec3(lo.x, i1.y, i1.z)), c[6]);
  float ym[8] = float[8](voxel_at(ivec3(i0.x, lo.y, i0.z)), voxel_at(ivec3(i1.x, lo.y, i0.z)), c[0], c[1],
                         voxel_at(ivec3(i0.x, lo.y, i1.z)), voxel_at(ivec3(i1.x, lo.y, i1.z)), c[4], c[5]);
  float zm[8] = float[8](voxel_at(ivec3(i0.x, i0.y, lo.z)), voxel_at(ivec3(i1.x, i0.y, lo.z)), voxel_at(ivec3(i0.x, i1.y, lo.z)),
                         voxel_at(ivec3(i1.x, i1.y, lo.z)), c[0], c[1], c[2], c[3]);
  return vec3(gradient_diff(xp, xm, f), gradient_diff(yp, ym, f), gradient_diff(zp, zm, f));
}

bool in_box(vec3 p, ivec3 lo, ivec3 hi) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  return all(greaterThanEqual(i0, lo)) && all(lessThan(i1, hi));
}

vec3 point_at(vec3 o, vec3 d, float t) { return vec3(o.x + t * d.x, o.y + t * d.y, o.z + t * d.z); }

// The crop box (RENDERING.md "Cropping"), as bt::Crop::keeps.
bool keeps(vec3 p) {
  if (P.crop_lo.w == 0.0) return true;
  bool inside = all(greaterThanEqual(p, P.crop_lo.xyz)) && all(lessThanEqual(p, P.crop_hi.xyz));
  return inside != (P.crop_hi.w != 0.0);
}

// Whether sample m lies in the search of last_in_box: before tlim, corners in [lo, hi), and
// with `crop` kept by the crop box.
bool in_search(vec3 o, vec3 d, float t0, float tlim, float j, float h, int m, ivec3 lo, ivec3 hi, bool crop) {
  float tm = t0 + (float(m) + j) * h;
  vec3 pm = point_at(o, d, tm);
  return tm <= tlim && in_box(pm, lo, hi) && (!crop || keeps(pm));
}

// The last sample k' >= k such that samples k+1 ... k' have their corners in [lo, hi) and, with
// `kept`, are kept by the crop (k when sample k+1 is not): positions along a ray are monotone, so
// the samples in a box form one interval, and so do the kept ones - inside a crop box, or outside
// an inverted one before it or after it (doubling, then bisection; as the reference's skip). With
// an inverted box the search stops a voxel short of the box when k lies before it and finds
// nothing when k lies within a voxel of it: short is exact (the next sample takes the full path),
// but the doubling could jump over a box thinner than its step. One search site per march
// iteration, for skips and runs alike: lavapipe runs every loop for every lane, at least once.
// Without a crop the search starts from where the ray leaves the box by the slab test: when
// samples k+1 and that one both lie in it, so does every sample between (one interval), and the
// doubling goes on from there; a guess that is off only costs the doubling and bisection of
// before. The result is the same sample either way (the climb through runs a hundred samples long
// cost the 2048^3 roots-only first frame 6%).
int last_in_box(vec3 o, vec3 d, float t0, float t1, float j, float h, int k, ivec3 lo, ivec3 hi, bool kept) {
  float tlim = t1;
  bool crop = kept && P.crop_lo.w != 0.0;
  if (crop && P.crop_hi.w != 0.0) {
    float c0, c1;
    float tk = t0 + (float(k) + j) * h;
    if (clip_box(o, d, P.crop_lo.xyz, P.crop_hi.xyz, c0, c1)) tlim = tk < c0 - 1.0 ? min(t1, c0 - 1.0) : tk > c1 + 1.0 ? t1 : tk;
  }
  int a = k, b = k + 1;
  if (!crop) {
    // Corners in [lo, hi) on an axis: lo <= p < hi - 1 there, away from the volume's faces.
    float c0, c1;
    clip_box(o, d, vec3(lo), vec3(hi - 1), c0, c1);
    float ke = floor((min(c1, tlim) - t0) / h - j) + float(P.passes.w);
    int e = ke > float(k + 1) ? int(min(ke, float(k + (1 << 24)))) : k;
    if (e > k + 1 && in_search(o, d, t0, tlim, j, h, e, lo, hi, false) && in_search(o, d, t0, tlim, j, h, k + 1, lo, hi, false)) {
      a = e;
      b = e + 1;
    }
  }
  for (;;) {
    if (!in_search(o, d, t0, tlim, j, h, b, lo, hi, crop)) break;
    int step = b - a;
    a = b;
    b = a + 2 * step;
  }
  while (b - a > 1) {
    int mid = a + (b - a) / 2;
    if (in_search(o, d, t0, tlim, j, h, mid, lo, hi, crop)) a = mid;
    else b = mid;
  }
  return a;
}

#ifdef BT_OWNED
// As last_in_box, for the samples whose voxel floor(p) stays in the tree box [lo, hi).
int last_in_tree(vec3 o, vec3 d, float t0, float t1, float j, float h, int k, ivec3 lo, ivec3 hi) {
  int a = k, b = k + 1;
  while (t0 + (float(b) + j) * h <= t1 && in_tree_box(point_at(o, d, t0 + (float(b) + j) * h), lo, hi)) {
    a = b;
    b = k + 2 * (b - k);
  }
  while (b - a > 1) {
    int mid = a + (b - a) / 2;
    float tm = t0 + (float(mid) + j) * h;
    if (tm <= t1 && in_tree_box(point_at(o, d, tm), lo, hi)) a = mid;
    else b = mid;
  }
  return a;
}
#endif

#ifdef BT_LEVEL_STEP
// The level and adaptive step (RENDERING.md "Level step"): after sample k of spacing 2^l, whose
// first corner lies in a box [lo, lo + 2^box_log) where every first corner has that spacing (a
// stand-in, a cell, a brick of voxel cells), the next sample that can be taken - the next
// multiple of 2^l, unless the first corner leaves the box before it (the samples between have
// its spacing and are not taken); DVR weighs sample k by the steps up to it. Straight-line code,
// so that it stays in the sample loop: the exit is the slab test's guess, checked on the samples
// themselves (floor(p) in the box, a convex set: two samples in it hold every one between).
int level_next(vec3 o, vec3 d, float t0, float j, float h, int k, int lstep, ivec3 lo, int box_log) {
  ivec3 hi = lo + (1 << box_log);
  float c0, c1;
  int e = k;
  if (clip_box(o, d, vec3(lo), vec3(hi), c0, c1)) {
    float ke = floor((c1 - t0) / h - j);
    e = ke > float(k) ? int(min(ke, float(k + (1 << 24)))) : k;
  }
  int m = ((k >> lstep) + 1) << lstep;
  e = min(e, m - 1);
  if (e > k && !in_tree_box(point_at(o, d, t0 + (float(e) + j) * h), lo, hi)) {
    --e;
    if (e > k && !in_tree_box(point_at(o, d, t0 + (float(e) + j) * h), lo, hi)) e = k;
  }
  // Then on while the next sample is still in the box: the guess is short by one at most but
  // where float rounding puts a sample on the box's face (constant bound: unrolled).
  for (int i = 0; i < 2; ++i)
    if (e + 1 < m && in_tree_box(point_at(o, d, t0 + (float(e + 1) + j) * h), lo, hi)) ++e;
  return min(m, e + 1);
}
#endif

// Bounds that spare a cropped ray its samples outside the box: keeps() still decides every
// sample, so these only need to be conservative (an extra step of margin each way). Keeping the
// box: no sample before k_first, none after t1. Keeping the outside: a sample found inside may
// jump to k_resume, the last sample before the ray leaves the box.
void crop_bounds(vec3 o, vec3 d, float t0, float j, float h, inout int k_first, inout float t1, out int k_resume) {
  k_resume = -1;
  if (P.crop_lo.w == 0.0) return;
  float c0, c1;
  bool hit = clip_box(o, d, P.crop_lo.xyz, P.crop_hi.xyz, c0, c1);
  if (P.crop_hi.w == 0.0) {
    if (!hit) {
      t1 = -1.0;  // nothing kept
      return;
    }
    k_first = max(k_first, int(floor((c0 - t0) / h - j)) - 1);
    t1 = min(t1, c1 + h);
  } else if (hit) {
    k_resume = int(floor((c1 - t0) / h - j)) - 1;
  }
}

// Lavapipe ends every loop of an invocation once all its loops together have run 65535
// iterations (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS, one counter per SIMD group of lanes): long
// rays whose samples each walk a tree ran into it and came back wrong. The bricktree shader
// therefore marches in passes of at most P.passes.y iterations of its march loop (0: no limit),
// keeping each ray's colour and opacity in its pixel and its next step in rays[] (-1: finished)
// between passes. The loops inside one iteration have bounds the host can count (walks, skip
// searches), except DVR's run loop, which is cut after P.passes.z steps (the next iteration
// takes the run's next sample the full way, which is what a run step equals): a pass is bounded
// by iterations, not steps, so the long runs of a coarse frame need few passes.
// The pixel of this invocation in its workgroup's 8x8 tile. Lavapipe runs a workgroup eight
// invocations at a time, in the order of gl_LocalInvocationIndex, in lockstep: each group of
// eight takes a 4x2 block of pixels rather than a row of eight, so that its rays stay closer
// together (the loops of a group run as long as its longest lane's). Bricktree frames 4-5%
// faster, dense 1-2% (RESULTS_HISTORY.md, tenth session); any bijection is correct on any device.
#if BT_LOCAL_SIZE != 8
#error "pixel(): tiles of 8x8 invocations"
#endif
ivec2 pixel() {
  uint i = gl_LocalInvocationIndex;
  uint lane = i & 7u, tile = i >> 3;
  ivec2 l = ivec2(int((tile & 1u) * 4u + (lane & 3u)), int((tile >> 1) * 2u + (lane >> 2)));
  return ivec2(gl_WorkGroupID.xy) * BT_LOCAL_SIZE + l;
}
#ifdef BT_PASSES
layout(std430, binding = BT_BINDING_RAYS) restrict buffer Rays { int rays[]; };
#endif

// A ray's span in the volume box and this pass's range of sample indices (the first pass from
// 0, or where the last pass stopped; cropping narrows it): false, and the ray finished, when it
// misses the box.
bool ray_begin(vec3 o, vec3 d, float j, int idx, out float t0, out float t1, out int k_first, out int it_end, out int k_resume) {
  k_first = 0;
  it_end = 1 << 30;
  k_resume = -1;
  if (!clip_box(o, d, vec3(0.0), vec3(P.dims.xyz - 1), t0, t1)) {
#ifdef BT_PASSES
    rays[idx] = -1;
#endif
    return false;
  }
#ifdef BT_PASSES
  if (P.passes.x == 0) k_first = rays[idx];
  if (P.passes.y > 0) it_end = P.passes.y;
#endif
  crop_bounds(o, d, t0, j, P.march.x, k_first, t1, k_resume);
  return true;
}


// The two loops' hand-over (march_dvr): true, and the sample loop left by the whole subgroup,
// when any of its lanes has a skip or a run at sample k (`ev`); a lane without one has finished
// sample k and takes k + 1 next.
bool subgroup_leaves(bool ev, inout int k) {
  bool leave = subgroupAny(ev);
  if (leave && !ev) ++k;
  return leave;
}


vec4 march_dvr(vec3 o, vec3 d, float j, int idx) {
  vec3 bg = P.background.rgb;
  float t0, t1;
  int k_first, it_end, k_resume;
  if (!ray_begin(o, d, j, idx, t0, t1, k_first, it_end, k_resume)) return vec4(bg, 0.0);
  float h = P.march.x;
  vec3 eye = eye_world(-d);
  vec3 c = vec3(0.0);
  float acc = 0.0;
  bool cull = (P.image.w & BT_FLAG_CULLING) != 0;
#ifdef BT_PASSES
  if (P.passes.x == 0) {  // a later pass: go on where the last one stopped
    vec4 s = imageLoad(target, pixel());
    c = s.rgb;
    acc = s.a;
  }
#endif
  int it = 0;  // iterations of the sample loop in this pass
  int k = k_first;
#ifdef BT_LEVEL_STEP
  // The first sample past the ray's end in the volume (crop aside): no sample stands for steps
  // beyond it (SEMANTICS.md "Level step").
  float te0, te1;
  clip_box(o, d, vec3(0.0), vec3(P.dims.xyz - 1), te0, te1);
  int k_stop = int(floor((te1 - t0) / h - j)) + 1;
  if (t0 + (float(k_stop - 1) + j) * h > te1) --k_stop;
  else if (t0 + (float(k_stop) + j) * h <= te1) ++k_stop;
#endif
  bool paused = false;  // this pass's iterations spent: the next pass goes on from k
  // Two loops: the inner one takes the samples one by one; a skip or a run (a final cell's
  // samples) leaves it, for the outer one's search of how far it goes and the run's compositing.
  // Lavapipe runs all code of a loop body every iteration, taken by a lane or not, so in one loop
  // the search cost every sample its price (a third of a dense turbulence frame without culling).
  // The lanes of a subgroup leave the inner loop together (subgroupAny), so that none waits in
  // the outer loop while the others march on: a lane without a skip or run of its own goes on
  // with its next sample after the outer loop's turn, and the lanes count iterations alike
  // (the host's passes). The samples taken, and their order, are those of the reference.
  for (;;) {
    ivec3 blo, bhi;
    bool jump = false, run = false, done = false, cell = false;
    float cell_v = 0.0;
    vec3 run_rgb = vec3(0.0);
    float run_a = 0.0;
    int run_log = 0;  // the run's samples are taken every 2^run_log (level and adaptive step)
    int run_from = 0;  // ... from this one on
    for (;; ++k) {
      float t = t0 + (float(k) + j) * h;
      if (t > t1) {
        done = true;
        break;
      }
#ifdef BT_PASSES
      if (it++ >= it_end) {
        paused = true;
        break;
      }
#endif
      vec3 p = point_at(o, d, t);
      bool take = keeps(p);
      if (!take) k = max(k, k_resume);
#ifdef BT_OWNED
      if (take && kOwned && !owned_at(p, blo, bhi)) {  // another process's samples: on to the tree's end
        k = last_in_tree(o, d, t0, t1, j, h, k, blo, bhi);
        take = false;
      }
#endif
      if (take) {
        jump = cull && skip_box(p, blo, bhi);
        if (!jump) {
          float cv[8];
          float v = sample_at(p, cv);
          vec4 tf = tf_lookup(v);
          float hs = h;
          int lstep = 0, k_next = k + 1;
          bool taken = true;
#ifdef BT_LEVEL_STEP
          // Spacing 2^l (SEMANTICS.md "Level step", "Adaptive step"): a sample is taken at the
          // multiples of 2^l and where its first corner enters the box that shares the spacing,
          // and stands for the steps up to the next taken one (level_next), which the loop
          // jumps to.
          lstep = step_log();
          if (lstep > 0) {
            taken = (k & ((1 << lstep) - 1)) == 0 ||
                         !in_tree_box(point_at(o, d, t0 + (float(k - 1) + j) * h), g_step_lo, g_step_lo + (1 << g_step_box));
            k_next = min(level_next(o, d, t0, j, h, k, lstep, g_step_lo, g_step_box), k_stop);
            if (!taken) tf.a = 0.0;
            hs = h * float(k_next - k);
          }
#endif
          if (tf.a > 0.0) {
            float a = correct_opacity(tf.a, hs);
            vec3 rgb = tf.rgb;
            if (kShading) rgb = shade(rgb, gradient_at(p, cv, v), eye);
            float w = (1.0 - acc) * a;
            c += w * rgb;
            acc += w;
          }
          sample_done(kShading && kTaps && tf.a > 0.0, taken);
          if (acc >= P.march.y) {
            done = true;
            break;
          }
#ifdef BT_RUNS
          // Written out (as in MIP): a helper taking the box inout cost the table's frames 5%,
          // its unconditional copies keeping more values live (session 19).
          ivec3 clo, chi;
          if (sample_cell(clo, chi)) {
            // Not through a level step's stand-in: there level_next() below jumps in this loop
            // (leaving it at every coarse sample for a run cost the roots-only frame 2.5x).
            cell = level_log() == 0;
            run_log = lstep;
            run_from = k_next;
            cell_v = cv[0];
            blo = clo;
            bhi = chi;
          }
#endif
#ifdef BT_LEVEL_STEP
          // (A run composites its taken samples itself.)
          if (lstep > 0 && !cell) k = k_next - 1;  // the loop's ++k takes it
#endif
        }
      }
      if (subgroup_leaves(jump || cell, k)) break;
    }
    if (done || paused) break;
#ifdef BT_RUNS
    // A run: the next samples whose corners all lie in the final cell that this sample's first
    // corner came from have that cell's value (cv[0]); shaded, with their gradient's taps in
    // the cell too (taps_lo/taps_hi: a voxel further on the sides they reach), zero gradient.
    // Transparent, they are jumped over; otherwise the taken ones (every 2^run_log-th, which the
    // level and adaptive step keep constant inside a cell) are composited one at a time as the
    // full path would (bit for bit), up to the last kept sample. Where the run ends is searched
    // before its loop, so that the loop only composites.
    if (cell) {
      vec4 tc = tf_lookup(cell_v);
      run = tc.a > 0.0;
      jump = !run;
      if (run && kShading && kTaps) {  // the taps' box in the cell: taps_lo/taps_hi
        if (kGradient == BT_GRADIENT_CENTRAL) blo += 1;
        bhi -= 1;
      }
      run_rgb = tc.rgb;
      run_a = correct_opacity(tc.a, h * float(1 << run_log));
    }
#endif
    if (jump || run) {
      int k_end = last_in_box(o, d, t0, t1, j, h, k, blo, bhi, run);
      if (jump) {
        k = k_end;
      } else {
        if (P.passes.y > 0) k_end = min(k_end, k + P.passes.z);
        // The run's taken samples after k: every 2^run_log-th from run_from, each standing for
        // 2^run_log steps, as long as all of them lie in the run; the loop goes on after them.
        int kt = run_from, cs = 1 << run_log;
        for (; kt + cs - 1 <= k_end; kt += cs) {
          float w = (1.0 - acc) * run_a;
          c += w * run_rgb;
          acc += w;
          if (acc >= P.march.y) break;
        }
        if (acc >= P.march.y) break;
        k = kt - 1;
      }
      ++k;
    }
  }
#ifdef BT_PASSES
  rays[idx] = paused ? k : -1;
  if (paused) return vec4(c, acc);
#endif
  float rest = 1.0 - acc;
  return vec4(c.r + rest * bg.r, c.g + rest * bg.g, c.b + rest * bg.b, acc);
}

// Maximum intensity projection, as the reference's march_mip: the TF's colour of the largest
// sample over the background with the TF's opacity. Between passes the running maximum waits
// in the pixel's x.
vec4 march_mip(vec3 o, vec3 d, float j, int idx) {
  vec3 bg = P.background.rgb;
  float t0, t1;
  int k_first, it_end, k_resume;
  if (!ray_begin(o, d, j, idx, t0, t1, k_first, it_end, k_resume)) return vec4(bg, 0.0);
  float h = P.march.x;
  bool cull = (P.image.w & BT_FLAG_CULLING) != 0;
  float mx = -BT_INF;
#ifdef BT_PASSES
  if (P.passes.x == 0) mx = imageLoad(target, pixel()).x;
#endif
  int it = 0;  // iterations of the sample loop in this pass
  int k = k_first;
  bool paused = false;
  for (;;) {  // the two loops of march_dvr, for the same reason
    ivec3 blo, bhi;
    bool jump = false, run = false, done = false;
    float cv0 = 0.0;
    for (;; ++k) {
      float t = t0 + (float(k) + j) * h;
      if (t > t1) {
        done = true;
        break;
      }
#ifdef BT_PASSES
      if (it++ >= it_end) {
        paused = true;
        break;
      }
#endif
      vec3 p = point_at(o, d, t);
      if (!keeps(p)) {
        k = max(k, k_resume);
      } else {
        g_ray_max = mx;
        jump = cull && skip_box(p, blo, bhi);
        if (!jump) {
          float cv[8];
          float v = sample_at(p, cv);
          int lstep = 0;
#ifdef BT_LEVEL_STEP
          lstep = level_log();
          if ((k & ((1 << lstep) - 1)) != 0) v = -BT_INF;  // not taken
#endif
          if (v > mx) mx = v;
#ifdef BT_RUNS
          // The samples whose corners all lie in corner 0's final cell have its value (as in
          // DVR): up to the last kept one, which must not count.
          ivec3 clo, chi;
          if (sample_cell(clo, chi) && lstep == 0) {
            run = true;
            cv0 = cv[0];
            blo = clo;
            bhi = chi;
          }
#endif
#ifdef BT_LEVEL_STEP
          if (lstep > 0) k = level_next(o, d, t0, j, h, k, lstep, g_cell_lo, lstep) - 1;  // as in DVR (the level step only)
#endif
        }
      }
      if (subgroup_leaves(jump || run, k)) break;
    }
    if (done || paused) break;
    if (jump || run) {  // one search site for both (as in DVR)
      int kl = last_in_box(o, d, t0, t1, j, h, k, blo, bhi, run);
      if (run && kl > k && cv0 > mx) mx = cv0;
      k = kl + 1;
    }
  }
#ifdef BT_PASSES
  rays[idx] = paused ? k : -1;
  if (paused) return vec4(mx, 0.0, 0.0, 0.0);
#endif
  if (!(mx > -BT_INF)) return vec4(bg, 0.0);
  vec4 tf = tf_lookup(mx);
  float rest = 1.0 - tf.a;
  return vec4(tf.a * tf.r + rest * bg.r, tf.a * tf.g + rest * bg.g, tf.a * tf.b + rest * bg.b, tf.a);
}

// The crossing between samples at a and b (the one at a below the iso-value or not), refined by
// bisection and shaded there, as the reference's march_iso.
vec4 iso_hit(vec3 o, vec3 d, float a, float b, bool below_a, float iso) {
  float cv[8];
  for (int i = 0; i < BT_ISO_BISECTIONS; ++i) {
    float m = 0.5 * (a + b);
    if ((sample_at(point_at(o, d, m), cv) < iso) == below_a) a = m;
    else b = m;
  }
  vec3 ph = point_at(o, d, 0.5 * (a + b));
  float vh = sample_at(ph, cv);
  vec4 tf = tf_lookup(iso);
  return vec4(shade_surface(tf.rgb, gradient_at(ph, cv, vh), eye_world(-d)), 1.0);
}

// Isosurface, as the reference's march_iso. Between passes the last sample's t, side and
// whether there was one wait in the pixel's x, y, z.
vec4 march_iso(vec3 o, vec3 d, float j, int idx) {
  vec3 bg = P.background.rgb;
  float t0, t1;
  int k_first, it_end, k_resume;
  if (!ray_begin(o, d, j, idx, t0, t1, k_first, it_end, k_resume)) return vec4(bg, 0.0);
  float h = P.march.x, iso = P.background.w;
  bool cull = (P.image.w & BT_FLAG_CULLING) != 0;
  bool have = false, below_prev = false;
  float t_prev = 0.0;
#ifdef BT_PASSES
  if (P.passes.x == 0) {
    vec4 s = imageLoad(target, pixel());
    t_prev = s.x;
    below_prev = s.y != 0.0;
    have = s.z != 0.0;
  }
#endif
  bool crop = P.crop_lo.w != 0.0;
  int it = 0;  // iterations of the sample loop in this pass
  int k = k_first;
  bool paused = false, hit = false;
  float t_hit = 0.0;  // the sample after the crossing (t_prev: the one before)
  // The two loops of march_dvr, for the same reason; the hit's bisection and shading after both,
  // once per ray, rather than in the loop's body, where every sample paid for them.
  for (;;) {
    ivec3 blo, bhi;
    bool skip = false, run = false, done = false, below = false;
    float t = 0.0;
    for (;; ++k) {
      t = t0 + (float(k) + j) * h;
      if (t > t1) {
        done = true;
        break;
      }
#ifdef BT_PASSES
      if (it++ >= it_end) {
        paused = true;
        break;
      }
#endif
      vec3 p = point_at(o, d, t);
      if (!keeps(p)) {  // pairs are of consecutive kept samples only
        have = false;
        k = max(k, k_resume);
      } else {
        skip = cull && skip_box(p, blo, bhi);
        float cv[8];
        below = sample_at(p, cv) < iso;
        if (have && below != below_prev) {
          hit = true;
          t_hit = t;
          break;
        }
        // One search site (as in DVR): a skip's box or corner 0's final cell on this sample's
        // side hold no crossing; not past a cropped-away sample, which must end the pair.
#ifdef BT_RUNS
        ivec3 clo, chi;
        if (!skip && sample_cell(clo, chi) && ((cv[0] < iso) == below)) {
          run = true;
          blo = clo;
          bhi = chi;
        }
#endif
        if (!skip && !run) {
          have = true;
          below_prev = below;
          t_prev = t;
        }
      }
      if (subgroup_leaves(skip || run, k)) break;
    }
    if (done || paused || hit) break;
    if (skip || run) {
      int kj = last_in_box(o, d, t0, t1, j, h, k, blo, bhi, crop);
      if (kj > k) {
        k = kj;
        t = t0 + (float(k) + j) * h;
      }
      have = true;
      below_prev = below;
      t_prev = t;
      ++k;
    }
  }
#ifdef BT_PASSES
  rays[idx] = paused ? k : -1;
  if (paused) return vec4(t_prev, below_prev ? 1.0 : 0.0, have ? 1.0 : 0.0, 0.0);
#endif
  if (hit) return iso_hit(o, d, t_prev, t_hit, below_prev, iso);
  return vec4(bg, 0.0);
}

void main() {
  load_frame();
  ivec2 px = pixel();
#ifdef BT_PROBE
  if (kProbe) {
    if (px.x >= P.dims.x || px.y >= P.dims.y * P.dims.z) return;
    ivec3 v = ivec3(px.x, px.y % P.dims.y, px.y / P.dims.y);
    float f = fetch(v);
    forget_cursors();
    float cv[8];
    float s1 = sample_at(vec3(v) + vec3(0.25), cv);
    imageStore(target, px, vec4(f, s1, sample_at(vec3(v) + vec3(0.25, -0.75, 1.25), cv), 0.0));
    return;
  }
#endif
  if (px.x >= P.image.x || px.y >= P.image.y) return;
  int idx = px.y * P.image.x + px.x;
#ifdef BT_PASSES
  if (P.passes.x == 0 && rays[idx] < 0) return;  // finished in an earlier pass
#endif
  vec3 o, d;
  camera_ray(px.x, px.y, o, d);
  float j = jitter(px.x, px.y, uint(P.stream.y));
  vec4 r;
#if BT_VARIANT_MODE == BT_MODE_MIP
  r = march_mip(o, d, j, idx);
#elif BT_VARIANT_MODE == BT_MODE_ISO
  r = march_iso(o, d, j, idx);
#else
  r = march_dvr(o, d, j, idx);
#endif
  imageStore(target, px, r);
}
