// report.md: the text of the report, from report.json's fields and the exact figures
// (fit/report.h).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/model/face_model.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "fit/report_json.h"

namespace pdeface::fit::report {

// report.md, from report.json's fields and the exact figures.
std::string report_markdown(const ordered_json& j, const ReportFigures& f, const FaceModel& model, const FitConfig& config,
                            const FitDiagnostics& diag);

}  // namespace pdeface::fit::report
