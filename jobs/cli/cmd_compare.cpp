// tracevol compare A B: golden-image testing from the command line. Reads two PNG/EXR images,
// prints every metric of core/image/image_compare.h, applies a threshold to the one --metric
// names and exits 0 (pass), 1 (fail, sizes differ) or 2 (the comparison could not be made).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/image/image_compare.h"
#include "core/image/image_io.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Metric { Ssim, Psnr, Rmse, BadFraction };

struct MetricInfo {
    Metric metric;
    const char* name;
    bool higher_passes;  // pass when value >= threshold (else value <= threshold)
    double default_threshold;
    double lo, hi;  // accepted thresholds
};

// Thresholds: SSIM 0.99 is the usual "visually the same" bar; PSNR 40 dB and RMSE 0.01 are the
// same bar for each other (RMSE 0.01 = 2.55 8-bit levels); bad-fraction 0.001 with the 2/255
// pixel threshold is check_golden's own, so by default this command gives the test suite's
// verdict (for two PNGs; check_golden quantises a float render first). That is also why
// bad-fraction is the default metric: on the 160x120 goldens, a 6x6 patch blanked out still scores
// SSIM ~0.997 (bad-fraction 0.0019, fails), while +-1 level noise everywhere scores SSIM ~0.995
// (bad-fraction 0, passes). SSIM is the metric for renders that are expected to differ slightly
// (another GPU, a changed sampler).
constexpr MetricInfo kMetrics[] = {
    {Metric::Ssim, "ssim", true, 0.99, -1.0, 1.0},
    {Metric::Psnr, "psnr", true, 40.0, -kInf, kInf},
    {Metric::Rmse, "rmse", false, 0.01, 0.0, kInf},
    {Metric::BadFraction, "bad-fraction", false, 0.001, 0.0, 1.0},
};

const MetricInfo& metric_named(const std::string& name) {
    for (const MetricInfo& m : kMetrics)
        if (name == m.name) return m;
    throw Error(ErrorKind::InvalidArgument, "--metric",
                "unknown metric '" + name + "' (expected ssim, psnr, rmse or bad-fraction)");
}

constexpr const char* kDefaultMetric = "bad-fraction";

double value_of(Metric metric, const CompareResult& r) {
    switch (metric) {
        case Metric::Ssim:
            return r.ssim;
        case Metric::Psnr:
            return r.psnr;
        case Metric::Rmse:
            return r.rmse;
        case Metric::BadFraction:
            return r.bad_fraction;
    }
    return std::numeric_limits<double>::quiet_NaN();
}

std::vector<OptionSpec> compare_specs() {
    return {
        {"metric", true, false,
         "NAME  what --threshold applies to: bad-fraction (default), ssim, psnr or rmse"},
        {"threshold", true, false,
         "X  pass limit (defaults: ssim 0.99, psnr 40, rmse 0.01, bad-fraction 0.001)"},
        {"pixel-threshold", true, false,
         "X  a pixel is bad when a channel differs by more than X (default 2/255)"},
        {"diff", true, false,
         "OUT.png  write a picture of the differences (missing folders are made)"},
        {"diff-gain", true, false, "G  amplification of the differences in --diff (default 10)"},
        {"json", false, false, "print a JSON object instead of the one-line summary"},
        {"help", false, false, "show this help"},
    };
}

constexpr const char* kHelp =
    "usage: tracevol compare A B [options]\n"
    "\n"
    "Compares image A (say, a render) with image B (its golden), PNG or EXR of the same size,\n"
    "as premultiplied RGBA in [0, 1] units, and prints every metric:\n"
    "  rmse          root mean square of the channel differences\n"
    "  psnr          20 log10(1 / rmse) dB; inf for identical images\n"
    "  ssim          mean SSIM (Wang et al. 2004; 11x11 Gaussian window, sigma 1.5, C1 = 0.01^2,\n"
    "                C2 = 0.03^2) over the R, G, B and A channels; 1 for identical images\n"
    "  max_abs       the largest channel difference and its pixel (x, y from the top left)\n"
    "  bad-fraction  the fraction of pixels with a channel differing by more than\n"
    "                --pixel-threshold\n"
    "--metric picks the one --threshold applies to: ssim and psnr pass when value >= threshold,\n"
    "rmse and bad-fraction when value <= threshold. The default, bad-fraction <= 0.001 with a\n"
    "pixel threshold of 2/255, is the verdict of the golden-image tests; SSIM forgives small\n"
    "changes spread thin (another GPU) but also small features gone missing.\n"
    "\n"
    "exit status: 0 pass; 1 fail, or the sizes differ; 2 bad arguments, an unreadable image or\n"
    "a --diff that cannot be written (its missing folders are made, as render's --out; a path\n"
    "through a file cannot be). With --json, values that are not finite (psnr of identical\n"
    "images; every metric when the sizes differ) are null.\n"
    "\n"
    "options:\n";

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

nlohmann::ordered_json finite_or_null(double v) {
    return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

std::string size_text(const Image& im) {
    return std::to_string(im.width) + "x" + std::to_string(im.height);
}

int run_compare(const std::vector<std::string>& argv) {
    const auto specs = compare_specs();
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << kHelp << format_options(specs);
        return 0;
    }
    if (args.positional().size() != 2)
        throw Error(ErrorKind::InvalidArgument, "compare",
                    "expects two image arguments, A and B (got " +
                        std::to_string(args.positional().size()) + ")");
    const std::string path_a = args.positional()[0], path_b = args.positional()[1];
    const MetricInfo& metric = metric_named(args.str_or("metric", kDefaultMetric));
    const double threshold = args.number_or("threshold", metric.default_threshold);
    if (!(threshold >= metric.lo && threshold <= metric.hi))
        throw Error(ErrorKind::InvalidArgument, "--threshold",
                    format_number(threshold) + " is outside [" + format_number(metric.lo) + ", " +
                        format_number(metric.hi) + "] for " + metric.name);
    CompareOptions options;
    options.pixel_threshold = args.number_or("pixel-threshold", options.pixel_threshold);
    if (!(options.pixel_threshold >= 0))
        throw Error(ErrorKind::InvalidArgument, "--pixel-threshold", "must be >= 0");
    options.diff_gain = args.positive_or("diff-gain", options.diff_gain);
    const std::optional<std::string> diff_path = args.str("diff");
    if (diff_path && lower_extension(*diff_path) != ".png")
        throw Error(ErrorKind::InvalidArgument, "--diff",
                    "'" + *diff_path + "' is not a .png path");

    const Image a = read_image(path_a);
    const Image b = read_image(path_b);
    const CompareResult r = compare_images(a, b, options);
    const double value = r.same_size ? value_of(metric.metric, r) : kInf;
    // NaN (from NaN pixels) fails either way round.
    const bool pass =
        r.same_size && (metric.higher_passes ? value >= threshold : value <= threshold);

    bool wrote_diff = false;
    if (diff_path) {
        if (r.same_size) {
            write_png(*diff_path, diff_image(a, b, options.diff_gain));
            wrote_diff = true;
        } else {
            std::fprintf(stderr, "tracevol compare: no diff written to %s: the sizes differ\n",
                         diff_path->c_str());
        }
    }

    if (args.flag("json")) {
        nlohmann::ordered_json j;
        j["a"] = path_a;
        j["b"] = path_b;
        j["size_a"] = {a.width, a.height};
        j["size_b"] = {b.width, b.height};
        j["same_size"] = r.same_size;
        j["metric"] = metric.name;
        j["threshold"] = threshold;
        const auto metric_or_null = [&](double v) {
            return r.same_size ? finite_or_null(v) : nlohmann::ordered_json(nullptr);
        };
        j["value"] = metric_or_null(value);
        j["pass"] = pass;
        j["rmse"] = metric_or_null(r.rmse);
        j["psnr"] = metric_or_null(r.psnr);
        j["ssim"] = metric_or_null(r.ssim);
        j["max_abs"] = metric_or_null(r.max_abs);
        j["max_at"] = r.same_size ? nlohmann::ordered_json{r.max_x, r.max_y}
                                  : nlohmann::ordered_json(nullptr);
        j["bad_pixels"] =
            r.same_size ? nlohmann::ordered_json(r.bad_pixels) : nlohmann::ordered_json(nullptr);
        j["bad_fraction"] = metric_or_null(r.bad_fraction);
        j["pixel_threshold"] = options.pixel_threshold;
        j["diff"] =
            wrote_diff ? nlohmann::ordered_json(*diff_path) : nlohmann::ordered_json(nullptr);
        std::cout << json_text(j, 2) << "\n";
        return pass ? 0 : 1;
    }

    if (!r.same_size) {
        std::printf("FAIL (size mismatch): %s is %s, %s is %s\n", path_a.c_str(),
                    size_text(a).c_str(), path_b.c_str(), size_text(b).c_str());
        return 1;
    }
    const std::string diff_note = wrote_diff ? " | diff: " + *diff_path : "";
    std::printf(
        "%s: %s %.6g (pass needs %s %.6g) | rmse %.6g, psnr %.2f dB, ssim %.6f, max_abs %.6g at "
        "(%d, %d), bad-fraction %.6g (%zu of %zu pixels differ by more than %.6g) | %s vs %s, "
        "%s%s\n",
        pass ? "PASS" : "FAIL", metric.name, value, metric.higher_passes ? ">=" : "<=", threshold,
        r.rmse, r.psnr, r.ssim, r.max_abs, r.max_x, r.max_y, r.bad_fraction, r.bad_pixels,
        pixel_count(a), options.pixel_threshold, path_a.c_str(), path_b.c_str(),
        size_text(a).c_str(), diff_note.c_str());
    return pass ? 0 : 1;
}

}  // namespace

int cmd_compare(const std::vector<std::string>& argv) {
    // Not run_cli's exit rule (1 for most errors): here 1 must mean "the images differ" and
    // nothing else, so a script can tell a failed comparison from one that could not be made.
    try {
        return run_compare(argv);
    } catch (const Error& e) {
        std::fprintf(stderr, "tracevol compare: error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tracevol compare: internal error: %s\n", e.what());
        return 2;
    }
}

}  // namespace tracevol::cli
