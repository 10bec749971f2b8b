// rcnav/data/dataset_io.h — writing and reading datasets (CSV, a directory of .npy, .npz).
//
// Formats (channel layout and units as in dataset.h; T = number of rows):
//  * csv: one header row, then one row per time step:
//      step, episode, location, target, x, y, heading, actuator,
//      distance_0..distance_16, colour_0..colour_16, contact_0..contact_16
//    step is the row index (0, 1, ...). Real values are printed with "%.17g", so the text reads
//    back to the identical double. Write-only (use npz/npy to re-use a dataset).
//  * npz: one array per channel: distance, colour, contact (T, 17) float64; actuator, x, y,
//    heading (T,) float64; location, target, episode (T,) int32; plus `meta`, a uint8 array
//    holding the UTF-8 bytes of a JSON object
//      {"format": "rcnav.dataset", "version": 1, "environment": ..., "seed": ..., "robot": ...,
//       "sample_period": ..., "steps": T}
//    In Python: json.loads(bytes(np.load(p)["meta"])).
//  * npy: a directory holding <channel>.npy for each channel above and meta.json (same JSON).
//
// read_dataset accepts an .npz file or an npy directory, checks every shape against T and
// throws rcnav::Error naming the file (and the channel) on anything malformed.
#pragma once

#include <string>

#include "rcnav/data/dataset.h"

namespace rcnav::data {

enum class DatasetFormat { kCsv, kNpy, kNpz };

// "csv" | "npy" | "npz" -> format; Error(field, ...) on anything else
DatasetFormat parse_dataset_format(const std::string& name, const std::string& field = "format");
const char* dataset_format_name(DatasetFormat f);

// Checks that every channel has the length implied by ds.steps(); Error("dataset.<channel>", ...).
void validate_dataset(const Dataset& ds);

// Writes ds to path (a file for csv/npz, a directory — created if missing — for npy).
// Error(kIo, path, ...) when writing fails.
void write_dataset(const Dataset& ds, const std::string& path, DatasetFormat format);
// Same, with the format named as a string ("csv" | "npy" | "npz").
void write_dataset(const Dataset& ds, const std::string& path, const std::string& format);

// Reads an .npz file or an npy directory written by write_dataset.
Dataset read_dataset(const std::string& path);

}  // namespace rcnav::data
