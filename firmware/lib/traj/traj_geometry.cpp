// Forward kinematics and segment tests for the body-collision and link-clearance checks.
#include "traj_geometry.h"

#include <math.h>

namespace {

const float kDegToRad = 3.14159265358979f / 180.0f;
// Relative size below which a cross product is rounding noise (float: ~6e-8 a
// step; links computed through a few sinf/cosf steps stay well inside 1e-5).
const float kSideTolerance = 1.0e-5f;

// Squared distance from point p to segment a-b, whose (dx, dy) = b - a and
// len2 = dx * dx + dy * dy the caller has (each segment serves two points).
float point_segment_distance2(ArmPoint p, ArmPoint a, float dx, float dy, float len2) {
  float u = 0.0f;
  if (len2 > 0.0f) {
    u = ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2;
    if (u < 0.0f) u = 0.0f;
    if (u > 1.0f) u = 1.0f;
  }
  const float ex = a.x + u * dx - p.x, ey = a.y + u * dy - p.y;
  return ex * ex + ey * ey;
}

// One Liang-Barsky boundary: narrows [t0, t1] to where p*t <= q holds; false if empty.
bool clip(float p, float q, float* t0, float* t1) {
  if (p == 0.0f) return q >= 0.0f;   // parallel to this boundary: inside or out entirely
  // r = q / p <= 0 <= t0 <= t1: neither bound moves, and no division (about
  // 150 cycles on the Due, where the upload check is soft float)
  if (p < 0.0f && q >= 0.0f) return true;
  const float r = q / p;
  if (p < 0.0f) {
    if (r > *t1) return false;
    if (r > *t0) *t0 = r;
  } else {
    if (r < *t0) return false;
    if (r < *t1) *t1 = r;
  }
  return true;
}

}  // namespace

void traj_default_geometry(TrajGeometry* g) {
  g->root_offset_m = PERSEUS_ROOT_OFFSET_M;
  g->link_m[0] = PERSEUS_L0_M;
  g->link_m[1] = PERSEUS_L1_M;
  g->link_m[2] = PERSEUS_L2_M;
  g->body_xmin_m = PERSEUS_BODY_XMIN_M;
  g->body_xmax_m = PERSEUS_BODY_XMAX_M;
  g->body_ymin_m = PERSEUS_BODY_YMIN_M;
  g->body_ymax_m = PERSEUS_BODY_YMAX_M;
}

void traj_forward(const TrajGeometry& g, const float theta_deg[PERSEUS_JOINTS], ArmPoint p[4]) {
  p[0].x = 0.0f;
  p[0].y = g.root_offset_m;
  float a = 0.0f;
  for (int j = 0; j < PERSEUS_JOINTS; ++j) {
    a += theta_deg[j];   // absolute angle of link j: the sum of the joints before it
    const float r = a * kDegToRad;
    p[j + 1].x = p[j].x + g.link_m[j] * sinf(r);
    p[j + 1].y = p[j].y + g.link_m[j] * cosf(r);
  }
}

void traj_forward(const float theta_deg[PERSEUS_JOINTS], ArmPoint p[4]) {
  TrajGeometry g;
  traj_default_geometry(&g);
  traj_forward(g, theta_deg, p);
}

bool traj_segment_hits_body(const TrajGeometry& g, ArmPoint a, ArmPoint b) {
  return traj_segment_hits_box(a, b, g.body_xmin_m, g.body_xmax_m, g.body_ymin_m, g.body_ymax_m);
}

bool traj_segment_hits_box(ArmPoint a, ArmPoint b, float xmin, float xmax, float ymin, float ymax) {
  const float dx = b.x - a.x, dy = b.y - a.y;
  float t0 = 0.0f, t1 = 1.0f;
  return clip(-dx, a.x - xmin, &t0, &t1) && clip(dx, xmax - a.x, &t0, &t1) &&
         clip(-dy, a.y - ymin, &t0, &t1) && clip(dy, ymax - a.y, &t0, &t1);
}

float traj_segment_distance(ArmPoint a, ArmPoint b, ArmPoint c, ArmPoint d) {
  const float abx = b.x - a.x, aby = b.y - a.y, cdx = d.x - c.x, cdy = d.y - c.y;
  const float ab2 = abx * abx + aby * aby, cd2 = cdx * cdx + cdy * cdy;
  // Proper crossing: c and d on opposite sides of a-b and a, b on opposite sides of c-d.
  // A side counts only beyond float rounding (kSideTolerance of the two lengths'
  // product): collinear links (an arm held straight) give cross products that are
  // rounding noise of either sign, and must not read as a crossing at distance 0.
  const float d1 = abx * (c.y - a.y) - aby * (c.x - a.x), d2 = abx * (d.y - a.y) - aby * (d.x - a.x);
  const float d3 = cdx * (a.y - c.y) - cdy * (a.x - c.x), d4 = cdx * (b.y - c.y) - cdy * (b.x - c.x);
  const float eps = kSideTolerance * sqrtf(ab2) * sqrtf(cd2);
  if (((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps)))
    return 0.0f;
  // Otherwise the shortest distance has an end point in it (touching gives 0
  // here too). The least square, then one root: sqrtf is monotonic, so this is
  // the least of the four distances to the bit.
  float m = point_segment_distance2(a, c, cdx, cdy, cd2);
  float v = point_segment_distance2(b, c, cdx, cdy, cd2);
  if (v < m) m = v;
  v = point_segment_distance2(c, a, abx, aby, ab2);
  if (v < m) m = v;
  v = point_segment_distance2(d, a, abx, aby, ab2);
  if (v < m) m = v;
  return sqrtf(m);
}
