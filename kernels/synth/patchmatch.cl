// PatchMatch nearest-neighbour fields (Barnes et al. 2009) in a parallel form.
// Twin: lib/synth/patchmatch_ref.cpp (same passes, same hash-based random numbers,
// same summation order, so both give the same field on the same features).
//
// Features: NF4 half4 per pixel (colour in CIELab + guide channels scaled by
// sqrt(guide_weight), zero padded, rounded to half precision: half the bytes of the
// random source reads, which at 1 Mpx no longer fit the cache as floats), rows tightly
// packed; the field kernels (pm_init,
// pm_pass, pm_exact) take the target's as float4 with a replicated border (`tf`, from
// pm_pad: the same values). A patch is PATCH_SIZE x
// PATCH_SIZE pixels centred on a pixel. Source patches lie fully inside the source
// (centres in [R, sw-1-R] x [R, sh-1-R], R = PATCH_SIZE / 2) and must be marked in
// `valid` (1 byte per source pixel); target patches sample the target with clamped
// (replicated) coordinates, so every target pixel has one.
// The field: match[i] = source patch centre (x, y) of target pixel i, (-1, -1) outside
// the target mask; dist[i] = SSD over the patch of the features.
//
// Defines: PATCH_SIZE (odd, 3..15), NF4 (1 or 2), SMASK (0: no source mask, 1: `valid` read).
#include "common/random.clh"

#include "common/abi.clh"

#pragma OPENCL FP_CONTRACT OFF

#ifndef PATCH_SIZE
#define PATCH_SIZE 7
#endif
#ifndef NF4
#define NF4 1
#endif
#ifndef SMASK
#define SMASK 1
#endif
#define PR (PATCH_SIZE / 2)

// Target features with a replicated border of PR pixels ((tw + 2 PR) x (th + 2 PR),
// pm_pad), so target pixel (x, y)'s clamped patch is the plain window whose top-left
// is padded pixel (x, y): the passes read it in place, without a copy or clamping.
#define TSTRIDE(tw) (((tw) + 2 * PR) * NF4)
inline __global const float4* target_patch(__global const float4* tpad, int tw, int x, int y) {
  return tpad + ((size_t)y * (tw + 2 * PR) + x) * NF4;
}

__kernel void pm_pad(__global const half* feat, int w, int h, __global float4* out) {
  const int x = get_global_id(0), y = get_global_id(1);
  const int pw = w + 2 * PR;
  if (x >= pw || y >= h + 2 * PR) return;
  const int sx = clamp(x - PR, 0, w - 1), sy = clamp(y - PR, 0, h - 1);
  for (int f = 0; f < NF4; ++f) out[((size_t)y * pw + x) * NF4 + f] = vload_half4(((size_t)sy * w + sx) * NF4 + f, feat);
}

// SSD between the target patch tp (rows tstride float4s apart) and the source patch centred at (cx, cy), one
// patch row at a time in float4 units (aligned loads: vloadn from a float pointer came
// out as 8-byte pieces on PoCL): per row two float4 sums of squared differences (even
// and odd units, two dependency chains), added to a float4 total; after each row the
// total's horizontal sum is compared with `best` and the SSD stops once it reaches it
// (the caller only accepts sums strictly below `best`). The twin repeats the same
// lane-wise order.
inline float hsum4(float4 v) { return (v.x + v.z) + (v.y + v.w); }
inline float hsum8(float8 v) { return hsum4(v.lo + v.hi); }
// (No float16 function argument: on x86 without AVX-512 clang warns that it changes the ABI.)

#define ROW_UNITS (PATCH_SIZE * NF4)

inline float patch_ssd(__global const float4* tp, int tstride, __global const half* sf, int sw, int cx, int cy,
                       float best) {
  float4 acc = (float4)(0.0f);
  __global const float4* t = tp;
  for (int dy = -PR; dy <= PR; ++dy, t += tstride) {
    const size_t row = ((size_t)(cy + dy) * sw + (cx - PR)) * NF4;  // in half4 units
    // Pairs of units as float8 (lo: even unit, hi: odd unit; one 8-lane source load and
    // conversion per pair), the odd last unit into the even lanes.
    __global const half* srow = sf + row * 4;
    float8 r8 = (float8)(0.0f);
    int k = 0;
#pragma unroll
    for (; k + 2 <= ROW_UNITS; k += 2) {
      const float8 d = (float8)(t[k], t[k + 1]) - vload_half8(0, srow + 4 * k);
      r8 += d * d;
    }
    float4 ra = r8.lo;
    if (k < ROW_UNITS) {
      const float4 da = t[k] - vload_half4(row + k, sf);
      ra += da * da;
    }
    acc += ra + r8.hi;
    const float total = hsum4(acc);
    if (total >= best) return total;
  }
  return hsum4(acc);
}

// SMASK 0 (no source mask): every centre in the range is usable, so the `valid` map is
// not read (one random byte load less per far candidate).
inline bool usable(int cx, int cy, int sw, int sh, __global const uchar* valid) {
#if SMASK
  return cx >= PR && cy >= PR && cx <= sw - 1 - PR && cy <= sh - 1 - PR && valid[(size_t)cy * sw + cx] != 0;
#else
  return cx >= PR && cy >= PR && cx <= sw - 1 - PR && cy <= sh - 1 - PR;
#endif
}

// Lower-bound filter. Every pixel has a patch descriptor: per feature channel, the
// patch's projection onto the four lowest separable DCT-II basis patches (orthonormal:
// DC and first cosine along x and y), NF4 float16 per pixel (lanes: basis k00, k01, k10,
// k11, each a float4 over the channels), and norm = (r, s): r = the norm of the rest of
// the patch (sqrt(energy - |projection|^2)), s = sqrt(1e-5 * energy), a bound on the
// rounding in r and in the projection. For patches a, b:
//   lb = |P a - P b|^2 + (r_a - r_b)^2 <= SSD(a, b)
// (orthogonal projection, triangle inequality on the rest). A candidate is skipped
// without computing its SSD when lb > (sqrt(best) + s_a + s_b)^2 + s_a^2 + s_b^2: its
// true SSD then exceeds `best` even allowing for float rounding, so the filter never
// changes the result, only skips work.
inline bool below_bound(__global const float16* sdesc, __global const float2* snorm, size_t ci, const float16* td,
                        float2 tn, float bd) {
  if (bd == INFINITY) return true;
  float lb = 0.0f;
  for (int f = 0; f < NF4; ++f) {
    const float16 d = sdesc[ci * NF4 + f] - td[f], q = d * d;
    lb += hsum8(q.lo + q.hi);
  }
  const float2 sn = snorm[ci];
  const float dr = sn.x - tn.x;
  lb += dr * dr;
  const float b = sqrt(bd) + sn.y + tn.y;
  return lb <= b * b + sn.y * sn.y + tn.y * tn.y;
}

// The bit of offset (dx, dy) from the best in the 5x5 window mask `tested`, 0 outside it.
inline uint window_bit(int dx, int dy) {
  return (abs(dx) <= 2 && abs(dy) <= 2) ? 1u << ((dy + 2) * 5 + (dx + 2)) : 0u;
}

// Tests source centre (cx, cy) against the current best; a strictly smaller distance wins.
// `tested`: the centres of the 5x5 window around the current best that were tested (and
// lost) while it was the best, one bit each; such a centre is not tested again (the same
// SSD against the same best: it loses again, so the skip is exact). A new best restarts
// the mask with the old best, which lost to it.
// (No lower-bound filter here: on PoCL the descriptor load of every candidate cost more
// than the SSDs it skipped, 12.1 -> 8.9 s CPU for a 512² field; pm_exact keeps it.)
inline void try_candidate(__global const float4* tp, int tstride, __global const half* sf, int sw, int sh,
                          __global const uchar* valid, int cx, int cy, int2* best, float* bd, uint* tested) {
  const int dx = cx - best->x, dy = cy - best->y;
  const uint bit = window_bit(dx, dy);
  if ((dx == 0 && dy == 0) || (*tested & bit) != 0u) return;
  if (usable(cx, cy, sw, sh, valid)) {
    const float d = patch_ssd(tp, tstride, sf, sw, cx, cy, *bd);
    if (d < *bd) {
      *bd = d;
      *best = (int2)(cx, cy);
      *tested = window_bit(-dx, -dy);
      return;
    }
  }
  *tested |= bit;
}

// Descriptor, first half: per pixel and float4 of features, the clamped row of the
// patch projected on the DC and first-cosine weights (wts[0..P), wts[P..2P)) and its
// energy: tmp[(i * NF4 + f) * 3 + {0, 1, 2}].
__kernel void pm_desc_rows(__global const half* feat, int w, int h, __global const float* wts,
                           __global float4* tmp) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  for (int f = 0; f < NF4; ++f) {
    float4 c0 = (float4)(0.0f), c1 = c0, e = c0;
    for (int k = 0; k < PATCH_SIZE; ++k) {
      const float4 v = vload_half4(((size_t)y * w + clamp(x + k - PR, 0, w - 1)) * NF4 + f, feat);
      c0 += wts[k] * v;
      c1 += wts[PATCH_SIZE + k] * v;
      e += v * v;
    }
    tmp[(i * NF4 + f) * 3 + 0] = c0;
    tmp[(i * NF4 + f) * 3 + 1] = c1;
    tmp[(i * NF4 + f) * 3 + 2] = e;
  }
}

// Descriptor, second half: the same weights down the column (clamped rows), giving the
// four basis projections, and the norms (r, s) described above.
__kernel void pm_desc_cols(__global const float4* tmp, int w, int h, __global const float* wts,
                           __global float16* desc, __global float2* norm) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  float energy = 0.0f, proj = 0.0f;
  for (int f = 0; f < NF4; ++f) {
    float4 k00 = (float4)(0.0f), k01 = k00, k10 = k00, k11 = k00, e = k00;
    for (int k = 0; k < PATCH_SIZE; ++k) {
      const size_t j = ((size_t)clamp(y + k - PR, 0, h - 1) * w + x) * NF4 + f;
      const float4 a0 = tmp[j * 3 + 0], a1 = tmp[j * 3 + 1];
      k00 += wts[k] * a0;
      k01 += wts[k] * a1;
      k10 += wts[PATCH_SIZE + k] * a0;
      k11 += wts[PATCH_SIZE + k] * a1;
      e += tmp[j * 3 + 2];
    }
    const float16 d = (float16)(k00, k01, k10, k11);
    desc[i * NF4 + f] = d;
    energy += hsum4(e);
    const float16 q = d * d;
    proj += hsum8(q.lo + q.hi);
  }
  norm[i] = (float2)(sqrt(max(energy - proj, 0.0f)), sqrt(1e-5f * energy));
}

// Packs CH-channel colour (its first CC channels) and GCH-channel guide (times
// gscale) into NF4 half4 features per pixel (round to nearest even), zero padded.
// Defines: CH (1..4), CC (1..CH), GCH (0..4), NF4.
#ifdef CH
__kernel void pm_pack(__global const float* color, __global const float* guide, float gscale, int w, int h,
                      __global half* feat) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  const size_t i = (size_t)y * w + x;
  __global half* out = feat + i * (4 * NF4);
  for (int f = 0; f < 4 * NF4; ++f) vstore_half_rte(0.0f, f, out);
  for (int c = 0; c < CC; ++c) vstore_half_rte(color[i * CH + c], c, out);
#if GCH > 0
  for (int c = 0; c < GCH; ++c) vstore_half_rte(guide[i * GCH + c] * gscale, CC + c, out);
#endif
}
#endif

// Initial field: `init` (clamped into the centre range) where given and usable,
// else a random usable centre valid_list[hash % n_valid]; then its distance.
__kernel void pm_init(__global const float4* tf, int tw, int th, __global const half* sf, int sw, int sh,
                      __global const uchar* valid, __global const int* valid_list, int n_valid,
                      __global const uchar* tmask, int use_tmask, __global const int2* init, int use_init,
                      __global int2* match, __global float* dist, uint seed) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= tw || y >= th) return;
  const size_t i = (size_t)y * tw + x;
  if (use_tmask && tmask[i] == 0) {
    match[i] = (int2)(-1, -1);
    dist[i] = 0.0f;
    return;
  }
  int2 c = (int2)(-1, -1);
  if (use_init) {
    const int2 m = init[i];
    const int2 cm = (int2)(clamp(m.x, PR, sw - 1 - PR), clamp(m.y, PR, sh - 1 - PR));
    if (m.x >= 0 && usable(cm.x, cm.y, sw, sh, valid)) c = cm;
  }
  if (c.x < 0) {
    const int v = valid_list[rt_below(rt_hash4(seed, (uint)x, (uint)y, 0xffffffffU), (uint)n_valid)];
    c = (int2)(v % sw, v / sw);
  }
  __global const float4* tp = target_patch(tf, tw, x, y);
  const int tstride = TSTRIDE(tw);
  match[i] = c;
  dist[i] = patch_ssd(tp, tstride, sf, sw, c.x, c.y, INFINITY);
}

// One parallel pass: every target pixel reads the field of the previous pass
// (match_in/dist_in) and writes its own entry of match_out/dist_out.
//   Propagation (jump > 0): the neighbours at distance `jump` left, right, up, down
//   propose their match shifted back by the jump (in that order).
//   stamp: per pixel 1 + the index of the last pass that changed its match (0: none
//   since pm_init). repeat_of (>= 0): the latest earlier pass with the same jump. A
//   neighbour whose stamp is <= repeat_of had the same match when that pass read it, so
//   this pixel tested the same proposal then; its best only improved since, so the
//   proposal cannot win now and is skipped (exact: the field is the same without it).
//   tested_io: per pixel the window mask of try_candidate for its current best (0 after
//   pm_init), carried from pass to pass while the best stays.
//   Random search: n_random samples around the current best, uniform in the window of
//   half-size r clipped to the centre range, r = radius, radius/2, ... (>= 1), then
//   n_local more with r = local_radius, local_radius/2, ...
// A candidate replaces the best only if it is usable and strictly better.
__kernel void pm_pass(__global const float4* tf, int tw, int th, __global const half* sf, int sw, int sh,
                      __global const uchar* valid, __global const int2* match_in, __global const float* dist_in,
                      __global int2* match_out, __global float* dist_out, __global const int* stamp_in,
                      __global int* stamp_out, __global uint* tested_io, int jump, int repeat_of, int radius, int n_random, int local_radius,
                      int n_local, uint seed, int pass) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= tw || y >= th) return;
  const size_t i = (size_t)y * tw + x;
  const int2 start = match_in[i];
  int2 best = start;
  float bd = dist_in[i];
  if (best.x < 0) {  // outside the target mask
    match_out[i] = best;
    dist_out[i] = bd;
    stamp_out[i] = stamp_in[i];
    return;
  }
  __global const float4* tp = target_patch(tf, tw, x, y);
  const int tstride = TSTRIDE(tw);
  uint tested = tested_io[i];  // this pixel's own entry only: read here, written at the end
  if (jump > 0) {
    // A proposal equal to an earlier one of this pass is skipped: it was rejected or is
    // the best already (the best only improves), so testing it again changes nothing.
    int2 seen[4];
    int n_seen = 0;
    for (int k = 0; k < 4; ++k) {
      const int dx = k == 0 ? -jump : (k == 1 ? jump : 0);
      const int dy = k == 2 ? -jump : (k == 3 ? jump : 0);
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= tw || ny >= th) continue;
      if (repeat_of >= 0 && stamp_in[(size_t)ny * tw + nx] <= repeat_of) continue;
      const int2 m = match_in[(size_t)ny * tw + nx];
      if (m.x < 0) continue;
      const int2 c = (int2)(m.x - dx, m.y - dy);
      bool dup = false;
      for (int j = 0; j < n_seen; ++j) dup = dup || (seen[j].x == c.x && seen[j].y == c.y);
      if (dup) continue;
      seen[n_seen++] = c;
      try_candidate(tp, tstride, sf, sw, sh, valid, c.x, c.y, &best, &bd, &tested);
    }
  }
  for (int s = 0; s < n_random + n_local; ++s) {
    const int r = s < n_random ? radius >> s : local_radius >> (s - n_random);
    if (r < 1) continue;
    const int lox = max(PR, best.x - r), hix = min(sw - 1 - PR, best.x + r);
    const int loy = max(PR, best.y - r), hiy = min(sh - 1 - PR, best.y + r);
    const uint h = (uint)(pass * 64 + s * 2);
    const int cx = lox + (int)rt_below(rt_hash4(seed, (uint)x, (uint)y, h), (uint)(hix - lox + 1));
    const int cy = loy + (int)rt_below(rt_hash4(seed, (uint)x, (uint)y, h + 1u), (uint)(hiy - loy + 1));
    try_candidate(tp, tstride, sf, sw, sh, valid, cx, cy, &best, &bd, &tested);
  }
  tested_io[i] = tested;
  match_out[i] = best;
  dist_out[i] = bd;
  stamp_out[i] = (best.x != start.x || best.y != start.y) ? pass + 1 : stamp_in[i];
}

// Exact nearest neighbour by brute force: every usable source centre in row-major
// order, the first strict minimum wins. Pixels outside the target mask get (-1, -1), 0.
__kernel void pm_exact(__global const float4* tf, int tw, int th, __global const half* sf, int sw, int sh,
                       __global const float16* tdesc, __global const float2* tnorm, __global const float16* sdesc,
                       __global const float2* snorm, __global const uchar* valid, __global const uchar* tmask, int use_tmask,
                       __global int2* match, __global float* dist) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= tw || y >= th) return;
  const size_t i = (size_t)y * tw + x;
  if (use_tmask && tmask[i] == 0) {
    match[i] = (int2)(-1, -1);
    dist[i] = 0.0f;
    return;
  }
  __global const float4* tp = target_patch(tf, tw, x, y);
  const int tstride = TSTRIDE(tw);
  float16 td[NF4];
  for (int f = 0; f < NF4; ++f) td[f] = tdesc[i * NF4 + f];
  const float2 tn = tnorm[i];
  int2 best = (int2)(-1, -1);
  float bd = INFINITY;
  for (int cy = PR; cy <= sh - 1 - PR; ++cy)
    for (int cx = PR; cx <= sw - 1 - PR; ++cx) {
      if (valid[(size_t)cy * sw + cx] == 0) continue;
      if (!below_bound(sdesc, snorm, (size_t)cy * sw + cx, td, tn, bd)) continue;
      const float d = patch_ssd(tp, tstride, sf, sw, cx, cy, bd);
      if (d < bd) {
        bd = d;
        best = (int2)(cx, cy);
      }
    }
  match[i] = best;
  dist[i] = bd;
}
