// Completion vote weights (Wexler et al. 2007, "Space-time completion of video", §3.2):
// the patch centred at target pixel i (matched, patch SSD dist[i]) votes with
//   w[i] = exp(-dist[i] / (2 sigma2) - depth[i] * log_gamma)
// i.e. its similarity exp(-d / 2 sigma²) (sigma² = a percentile of the field's distances,
// chosen on the host) times Wexler's confidence gamma^-depth (depth = distance of the
// centre into the hole in pixels, 0 for known centres): patches near the known boundary
// dominate, so structure grows inward from the boundary. The exponent is clamped at
// -80 so a pixel whose patches are all poor still gets a (tiny, nonzero) weight.
// Unmatched pixels (match.x < 0) get 0. The sums over these weights are em_vote
// (kernels/synth/vote.cl). Twin: lib/synth/inpaint_ref.cpp (ref::completionWeights).

__kernel void inpaint_weights(__global const int2* match, __global const float* dist, __global const float* depth, int n,
                              float inv_two_sigma2, float log_gamma, __global float* w) {
  const int i = get_global_id(0);
  if (i >= n) return;
  if (match[i].x < 0) {
    w[i] = 0.0f;
    return;
  }
  const float e = -dist[i] * inv_two_sigma2 - depth[i] * log_gamma;
  w[i] = exp(fmax(e, -80.0f));
}
