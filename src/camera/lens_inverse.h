#pragma once
// The inverse Q: (pixel_x, pixel_y, level) → (u1, u2), fitted on the forward estimates. Private
// to the camera module.

#include "lens_problem.h"
#include "orthocal/core/scattered_fit.h"

namespace orthocal::camera {

// Q on the forward estimates ŷ = P̂(u) (conclusion 3) at u points that fill the views' coverage:
// the observed u and a grid over the views' hulls of them (the observed corners alone leave gaps
// between the tags, where a high degree would swing). The degree is the lowest whose round trip
// |P̂(Q(ŷ)) − ŷ| stays within 0.01 px on a second grid, offset by half a step, or else the one of
// lowest RMS there (from two below the forward degree, until three degrees in a row bring
// nothing), at most max_degree; it goes to *degree_out. Q need only start Newton's method well;
// Newton makes the unprojection exact. A strong barrel lens in the pinhole core has a nearly
// singular inverse (its radial map flattens out before the corners), which no global polynomial
// follows closely: there Q alone is a start, not an answer. Throws InputError when not even the
// lowest degree can be fitted.
ScatteredFit FitInverse(const LensFit& forward, int max_degree, int* degree_out);

}  // namespace orthocal::camera
