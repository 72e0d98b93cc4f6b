// Golden-image comparison: a stated metric with thresholds (compare_images), structural
// similarity (ssim), a picture of where two images differ (diff_image), and the golden-test helper
// that either regenerates a golden or compares against it and leaves _rendered and _diff images for
// a failure (check_golden). No gtest here, so tests and a `tracevol compare` command share it.
// Depends on core/image.
#pragma once

#include <cstddef>
#include <string>

#include "core/image/image.h"

namespace tracevol {

// The metric: per-channel absolute difference of *premultiplied* RGBA (colour times alpha, and
// alpha), in [0, 1] units (1/255 is one 8-bit level). Premultiplied, because that is what a
// viewer sees over any background and because colour under (near-)transparent pixels is
// undefined or quantisation noise in straight alpha. Depth is not compared. A pixel is "bad"
// when its largest channel difference exceeds pixel_threshold; the comparison passes when the
// fraction of bad pixels is at most max_bad_fraction. A NaN anywhere makes its pixel bad.
struct CompareOptions {
    // 2 levels: an 8-bit golden against a float render differs by up to ~1 level from
    // quantisation alone; check_golden quantises first, so this leaves 2 levels for
    // floating-point differences between compilers and CPUs.
    double pixel_threshold = 2.0 / 255.0;
    // 0.1%: 4 pixels of a 64x64 image, 65 of 256x256 (edge pixels of thin lines may flip).
    double max_bad_fraction = 0.001;
    // diff_image amplification in check_golden's _diff output.
    double diff_gain = 10.0;
};

struct CompareResult {
    bool pass = false;
    bool same_size = false;
    double max_abs = 0;          // largest channel difference, [0, 1] units (+inf for NaN)
    int max_x = -1, max_y = -1;  // where max_abs occurs (first such pixel, row 0 = top)
    double rmse = 0;             // sqrt(mean of squared differences over all 4 channels)
    double psnr = 0;             // 20 log10(1 / rmse) dB; +inf when identical
    double ssim = 0;             // ssim(rendered, golden); 0 when the sizes differ
    std::size_t bad_pixels = 0;
    double bad_fraction = 0;  // bad_pixels / pixel count (1 when the sizes differ)
    std::string summary;      // one line: verdict, metric values and thresholds
};

// Compares two images of any size; a size mismatch is a failed result, not an exception.
// Throws Error(InvalidArgument) only for a malformed Image (see check_image).
CompareResult compare_images(const Image& rendered, const Image& golden,
                             const CompareOptions& options);

// Mean structural similarity (Wang, Bovik, Sheikh, Simoncelli 2004, "Image quality assessment: from
// error visibility to structural similarity", eq. (13) with the paper's constants): an 11x11
// Gaussian window (sigma 1.5, normalised), C1 = (0.01 L)^2, C2 = (0.03 L)^2, L = 1, each window's
// SSIM averaged over every position where the window lies inside the image (no padding, as the
// paper's reference code does) and over the four channels of *premultiplied* RGBA, for the same
// reason as the metric above (and so alpha changes count, which a luma-only SSIM would miss). An
// image narrower or shorter than 11 pixels uses a window of its full width or height (the Gaussian
// truncated there and renormalised). 1 exactly for identical images, symmetric in a and b, at most
// 1 for non-negative data; NaN when any value is NaN. Values are not clamped: L = 1 assumes [0, 1]
// data. Throws Error(InvalidArgument) when the sizes differ.
double ssim(const Image& a, const Image& b);

// Where a and b differ: per pixel, colour channel c is min(1, gain * max(|dc|, |dA|)) of the
// premultiplied differences (so alpha-only differences show as grey), alpha 1; NaN shows as 1.
// Throws Error(InvalidArgument) when the sizes differ.
Image diff_image(const Image& a, const Image& b, double gain = 10.0);

struct GoldenCheck {
    bool pass = false;
    bool updated = false;       // the golden was written instead of compared
    CompareResult compare;      // filled when a comparison ran
    std::string rendered_path;  // written on failure, else empty
    std::string diff_path;      // written on failure when the sizes match, else empty
    std::string message;        // what happened, naming the files; for a test failure or a CLI
};

// With `update`, writes `rendered` to golden_path (PNG or EXR by extension) and passes.
// Otherwise reads the golden (a PNG golden is compared against the render quantised exactly as
// write_png would store it, so a deterministic render matches bit for bit) and compares. On
// failure (including a missing or unreadable golden) writes <output_dir>/<golden stem>_rendered.png
// and, if the sizes match, <golden stem>_diff.png; on success removes stale ones. output_dir ""
// means $TRACEVOL_GOLDEN_OUT if set, else "golden_out" in the working directory (under ctest:
// the build tree, never the source tree).
GoldenCheck check_golden(const Image& rendered, const std::string& golden_path,
                         const CompareOptions& options, bool update,
                         const std::string& output_dir = "");

// True when the environment asks golden tests to regenerate: TRACEVOL_UPDATE_GOLDEN=1.
bool golden_update_requested();

}  // namespace tracevol
