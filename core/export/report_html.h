// The discrepancy report as one self-contained HTML page (no scripts, fonts or images from
// elsewhere): inline SVG plots - the rotational and translational discrepancy of every joint
// and candidate type, the measured-vs-modelled scatter of every pose (like the paper's
// Fig. 10), a histogram of the poses' sigma_r - and the report's tables.
#pragma once

#include <string>

#include "core/export/report.h"

namespace handkin {

std::string ReportHtml(const Report& report);

}  // namespace handkin
