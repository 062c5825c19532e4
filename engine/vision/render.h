#pragma once
// A rendered RGB-D camera, for tests and demos (docs/vision.md, "Rendered
// frames"): depth exact from convex volumes (each pixel's ray cut against
// every body's face planes), colours per body with diffuse shading, glass
// that shows the liquid inside up to a fill height, and a camera's faults:
// depth noise, holes, dropped depth at edges, colour noise and a lighting
// gradient across the image.
#include <cstdint>
#include <optional>
#include <vector>

#include "geometry/convex.h"
#include "vision/camera.h"
#include "vision/frame.h"

namespace kvp::vision {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

struct RenderBody {
  geometry::ConvexSet volume;  // world frame; one object (its bodies' union is what is seen)
  Rgb colour;                  // its surface, or the glass's tint
  // Glass filled up to this world height (m) with `liquid`: a ray that
  // passes through the object below it shows the liquid through the tint.
  std::optional<double> liquid_top;
  Rgb liquid;
};

struct RenderOptions {
  double depth_noise = 0.002;    // m, standard deviation
  double hole_fraction = 0.01;   // of the pixels, depth 0 at random
  double edge_dropout = 0.5;     // chance that a pixel on a depth edge (> 3 cm step) has no depth
  double colour_noise = 5.0;     // standard deviation per channel (0..255)
  double gradient = 0.4;         // brightness falls by this fraction across the image
  double glass_tint = 0.3;       // how much of the glass's own colour a liquid pixel keeps
  double near = 0.05, far = 10;  // m: the sensor's depth range
  std::uint64_t seed = 1;
};

// @throws kvp::ValidationError if the camera is not usable (Camera::check).
Frame render(const Camera& camera, const std::vector<RenderBody>& bodies, const RenderOptions& options = {});

}  // namespace kvp::vision
