// SPDX-License-Identifier: Apache-2.0
// bt-compare: per-channel differences of two images, RMSE, PSNR, pixels over a tolerance, and an
// optional false-colour difference image. Exit code 0: within tolerance, 1: not (or error).
#include <cmath>
#include <cstdio>

#include "image.h"
#include "image_compare.h"
#include "output_guard.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Compare two images (PNG or EXR) in linear float."};
  std::string a, b, diff;
  float tolerance = 0, scale = 0.1f;
  uint64_t allowed = 0;
  app.add_option("a", a, "first image")->required();
  app.add_option("b", b, "second image")->required();
  app.add_option("-t,--tolerance", tolerance, "per-channel tolerance (linear)");
  app.add_option("--allowed", allowed, "pixels allowed over the tolerance");
  app.add_option("--diff", diff, "write a false-colour difference image here");
  app.add_option("--scale", scale, "difference mapped to full red in --diff");
  return bt::tool::run("bt-compare", app, argc, argv, [&]() -> int {
    if (!(tolerance >= 0) || !std::isfinite(tolerance)) throw bt::Error("--tolerance must be a finite number >= 0");
    if (!(scale > 0) || !std::isfinite(scale)) throw bt::Error("--scale must be a finite number > 0");
    bt::OutputPlan plan;
    plan.read(a);
    plan.read(b);
    plan.write(diff, {bt::OutputKind::Image, false, {}});
    plan.check();
    const bt::Image ia = bt::read_image(a), ib = bt::read_image(b);
    const bt::ImageDiff d = bt::compare_images(ia, ib, tolerance);
    std::printf("max abs   R %.6g G %.6g B %.6g A %.6g (worst pixel %d,%d)\n", d.max_abs[0], d.max_abs[1], d.max_abs[2],
                d.max_abs[3], d.worst_x, d.worst_y);
    std::printf("mean abs  R %.6g G %.6g B %.6g A %.6g\n", d.mean_abs[0], d.mean_abs[1], d.mean_abs[2], d.mean_abs[3]);
    std::printf("rmse %.6g  psnr %.2f dB  over tolerance %g: %llu of %d pixels\n", d.rmse, d.psnr, tolerance,
                (unsigned long long)d.over_tolerance, ia.width * ia.height);
    if (!diff.empty()) bt::write_image(diff, bt::difference_image(ia, ib, scale));
    return d.over_tolerance <= allowed ? 0 : 1;
  });
}
