#include "arkdem/io/xdmf.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace arkdem {

namespace {
// One time step of a [T, N, k] (or [T, N]) dataset: a hyperslab (start, stride, count) of the HDF5 data.
void slab(std::ofstream& o, const std::string& h5, const char* dataset, std::size_t t, std::size_t steps,
          std::size_t n, int k, const char* number, int precision) {
  const std::string tail = k ? " " + std::to_string(k) : "";
  const int rank = k ? 3 : 2;
  o << "        <DataItem ItemType=\"HyperSlab\" Dimensions=\"" << n << tail << "\" Type=\"HyperSlab\">\n"
    << "          <DataItem Dimensions=\"3 " << rank << "\" Format=\"XML\">" << t << " 0" << (k ? " 0" : "") << "  1 1"
    << (k ? " 1" : "") << "  1 " << n << tail << "</DataItem>\n"
    << "          <DataItem Dimensions=\"" << steps << " " << n << tail << "\" NumberType=\"" << number
    << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << h5 << ":" << dataset << "</DataItem>\n"
    << "        </DataItem>\n";
}
}  // namespace

void write_xdmf(const std::string& xdmf_path, const std::string& h5, std::size_t n, const std::vector<double>& times) {
  const std::string tmp = xdmf_path + ".tmp";
  {
    std::ofstream o(tmp);
    if (!o) throw std::runtime_error(xdmf_path + ": cannot write the XDMF sidecar");
    o.precision(17);
    const std::size_t steps = times.size();
    o << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
      << "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (std::size_t t = 0; t < steps; ++t) {
      o << "    <Grid Name=\"step " << t << "\" GridType=\"Uniform\">\n"
        << "      <Time Value=\"" << times[t] << "\"/>\n"
        << "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n"
        << "      <Geometry GeometryType=\"XYZ\">\n";
      slab(o, h5, "/particles/position", t, steps, n, 3, "Float", 8);
      o << "      </Geometry>\n"
        << "      <Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "        <DataItem Dimensions=\"" << n << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5
        << ":/particles/radius</DataItem>\n      </Attribute>\n"
        << "      <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n";
      slab(o, h5, "/particles/velocity", t, steps, n, 3, "Float", 8);
      o << "      </Attribute>\n      <Attribute Name=\"angular_velocity\" AttributeType=\"Vector\" Center=\"Node\">\n";
      slab(o, h5, "/particles/angular_velocity", t, steps, n, 3, "Float", 8);
      o << "      </Attribute>\n      <Attribute Name=\"active\" AttributeType=\"Scalar\" Center=\"Node\">\n";
      slab(o, h5, "/particles/active", t, steps, n, 0, "UChar", 1);
      o << "      </Attribute>\n    </Grid>\n";
    }
    o << "    </Grid>\n  </Domain>\n</Xdmf>\n";
    if (!o) throw std::runtime_error(xdmf_path + ": cannot write the XDMF sidecar");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, xdmf_path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(xdmf_path + ": cannot move the XDMF sidecar into place: " + ec.message());
  }
}

}  // namespace arkdem
