// One entry point for "a field the user named": a file path (any supported format) or a
// builtin analytic field "builtin:NAME[:N][:key=value...]". Depends on the readers and the
// builtin fields.
#pragma once

#include <memory>
#include <string>

#include "core/field/builtin/analytic_field.h"
#include "core/field/readers/field_reader.h"
#include "core/field/vector_field.h"

namespace tracevol {

// The grid field named by `name`: read from a file, or a builtin sampled onto its grid.
VectorField load_field(const std::string& name, const ReadOptions& options = {}, int threads = 0);

// The exact analytic field behind a builtin name (nullptr for files).
std::unique_ptr<AnalyticField> load_analytic_field(const std::string& name);

}  // namespace tracevol
