#pragma once
// Border rules shared by the C++ twins (the kernels' versions are in kernels/common/image.clh).
#include <algorithm>

namespace retex {

// OpenCV's BORDER_REFLECT_101: ... 2 1 | 0 1 2 ... n-1 | n-2 n-3 ...
inline int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) {
    if (i < 0) i = -i;
    if (i >= n) i = 2 * n - 2 - i;
  }
  return i;
}

inline int clampIndex(int i, int n) { return std::clamp(i, 0, n - 1); }

}  // namespace retex
