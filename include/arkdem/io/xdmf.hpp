// XDMF sidecar of a result file: ParaView (or VisIt) opens it as a time series of points with radius, velocity,
// angular velocity and active flag, each time step a hyperslab of the HDF5 datasets (docs/visualization.md).
#pragma once
#include <string>
#include <vector>

namespace arkdem {

// Writes `xdmf_path` (through a temporary file and a rename) describing `h5_name` (a path relative to the sidecar's
// folder) with `particles` points at the given saved times.
void write_xdmf(const std::string& xdmf_path, const std::string& h5_name, std::size_t particles,
                const std::vector<double>& times);

}  // namespace arkdem
