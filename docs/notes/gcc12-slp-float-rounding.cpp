// GCC 12.2 -O2 miscompile found while testing the C3D reader: the SLP vectoriser drops the
// double->float->double rounding of adjacent lanes. Expected (-O1, clang, or
// -fno-tree-slp-vectorize): 1.0000000474974513 -1.2499999720603228 100.00000149011612.
// Observed with g++ 12.2 -O2: 1 -1.25 100.00000149011612.
#include <cstdio>
struct v3 { double x, y, z; };
__attribute__((noinline)) void f(v3* p, int n) {
  for (int i = 0; i < n; ++i) {
    v3 q = p[i];
    p[i] = v3{1000.0 * double(float(q.x / 1000)), 1000.0 * double(float(q.y / 1000)), 1000.0 * double(float(q.z / 1000))};
  }
}
int main() { v3 a[2] = {{1, -1.25, 100}, {1, -1.25, 100}}; f(a, 2); std::printf("%.17g %.17g %.17g\n", a[1].x, a[1].y, a[1].z); }
