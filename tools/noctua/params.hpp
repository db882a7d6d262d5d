#pragma once
/// One list of each stage's Params fields drives loading them from YAML (`--params FILE.yaml`),
/// overriding them, and writing the effective values into summary.json.

#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/pipeline.hpp"

namespace noctua::cli {

/// Loads the sections filter, slicer, detector and corners of a YAML file over the defaults in
/// params. Unknown keys, wrong types and values that fail Validate() are errors naming the file,
/// line, column and field path.
void LoadPipelineParams(const std::filesystem::path& yaml, PipelineParams& params);

/// The effective parameters, section by section, as JSON.
nlohmann::json PipelineParamsJson(const PipelineParams& params);

}  // namespace noctua::cli
