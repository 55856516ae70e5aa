// 3MF export of printable components (§6): an OPC zip container written here (STORED entries with
// CRC-32, no compression library) holding 3D/3dmodel.model (unit="millimeter"), [Content_Types].xml
// and _rels/.rels. One mesh object per input mesh, placed by the build at identity or by the given
// build items (print plates: print_plate.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"

namespace icomp {

// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), as zip stores it.
inline uint32_t crc32(const std::string& bytes) {
  static constexpr auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char b : bytes) crc = table[(crc ^ b) & 0xFFu] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

struct ZipEntry {
  std::string name;  // path inside the archive, '/' separated
  std::string data;
};

// A zip archive of STORED entries. Zip32 only: fails when an entry or the archive reaches 4 GiB or
// there are more than 65535 entries. The timestamp is fixed (1980-01-01) so output is reproducible.
inline Expected<std::string> zip_stored(const std::vector<ZipEntry>& entries) {
  if (entries.size() > 0xFFFFu)
    return make_error(ErrorCode::InvalidArgument, "zip: " + std::to_string(entries.size()) + " entries exceed 65535");
  std::string out, central;
  auto u16 = [](std::string& s, uint32_t v) { s.push_back(char(v & 0xFF)); s.push_back(char((v >> 8) & 0xFF)); };
  auto u32 = [&](std::string& s, uint32_t v) { u16(s, v & 0xFFFF); u16(s, v >> 16); };
  const uint32_t dos_time = 0, dos_date = (0u << 9) | (1u << 5) | 1u;
  for (const ZipEntry& e : entries) {
    if (e.name.empty() || e.name.size() > 0xFFFFu)
      return make_error(ErrorCode::InvalidArgument, "zip: entry name '" + e.name + "' is empty or too long");
    if (static_cast<uint64_t>(e.data.size()) >= 0xFFFFFFFFull ||
        static_cast<uint64_t>(out.size()) + e.data.size() + 30 + e.name.size() >= 0xFFFFFFFFull)
      return make_error(ErrorCode::InvalidArgument, "zip: entry '" + e.name + "' exceeds the 4 GiB zip32 limit");
    const uint32_t crc = crc32(e.data), size = static_cast<uint32_t>(e.data.size());
    const uint32_t offset = static_cast<uint32_t>(out.size());
    auto common = [&](std::string& s) {  // version needed .. name length: shared by both headers
      u16(s, 10); u16(s, 0); u16(s, 0); u16(s, dos_time); u16(s, dos_date);
      u32(s, crc); u32(s, size); u32(s, size); u16(s, static_cast<uint32_t>(e.name.size()));
    };
    u32(out, 0x04034b50u);
    common(out);
    u16(out, 0);  // extra field length
    out += e.name;
    out += e.data;
    u32(central, 0x02014b50u);
    u16(central, 20);  // version made by
    common(central);
    u16(central, 0); u16(central, 0); u16(central, 0);  // extra, comment, disk
    u16(central, 0); u32(central, 0);                   // internal, external attributes
    u32(central, offset);
    central += e.name;
  }
  if (static_cast<uint64_t>(out.size()) + central.size() >= 0xFFFFFFFFull)
    return make_error(ErrorCode::InvalidArgument, "zip: archive exceeds the 4 GiB zip32 limit");
  const uint32_t central_offset = static_cast<uint32_t>(out.size());
  out += central;
  u32(out, 0x06054b50u);
  u16(out, 0); u16(out, 0);
  u16(out, static_cast<uint32_t>(entries.size())); u16(out, static_cast<uint32_t>(entries.size()));
  u32(out, static_cast<uint32_t>(central.size())); u32(out, central_offset);
  u16(out, 0);
  return out;
}

inline std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;  // XML 1.0 forbids other controls
    }
  }
  return out;
}

// A build item: one placement of an object (an index into the meshes) and its metadata, whose
// names are written in icomp's namespace (kThreemfIcompNamespace, prefix "icomp:").
struct ThreemfItem {
  int object = 0;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // object coordinates → build coordinates (mm)
  std::vector<std::pair<std::string, std::string>> metadata;
};

inline constexpr const char* kThreemfIcompNamespace = "urn:icomp:3mf:2026";

// The 3D/3dmodel.model document: coordinates are written as they are, in millimetres. Without
// items the build places every mesh once, at identity.
inline Expected<std::string> threemf_model_xml(const std::vector<Mesh>& meshes, const std::vector<ThreemfItem>& items = {}) {
  bool any_metadata = false;
  for (const ThreemfItem& item : items) {
    if (item.object < 0 || item.object >= static_cast<int>(meshes.size()))
      return make_error(ErrorCode::InvalidArgument, "3mf: a build item names object " + std::to_string(item.object) + " of " +
                                                        std::to_string(meshes.size()));
    if (!item.transform.allFinite() || item.transform.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      return make_error(ErrorCode::InvalidArgument, "3mf: a build item's transform is not affine");
    any_metadata = any_metadata || !item.metadata.empty();
  }
  std::string x =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<model unit=\"millimeter\" xml:lang=\"en-US\" "
      "xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\"";
  if (any_metadata) x += std::string(" xmlns:icomp=\"") + kThreemfIcompNamespace + "\"";
  x += ">\n <resources>\n";
  char buf[96];
  for (size_t m = 0; m < meshes.size(); ++m) {
    const Mesh& mesh = meshes[m];
    const std::string who = mesh.name.empty() ? "mesh " + std::to_string(m) : mesh.name;
    ICOMP_TRY(validate_mesh(mesh));
    if (mesh.F.rows() == 0) return make_error(ErrorCode::InvalidArgument, "3mf: " + who + " has no faces");
    x += "  <object id=\"" + std::to_string(m + 1) + "\" type=\"model\" name=\"" + xml_escape(who) +
         "\">\n   <mesh>\n    <vertices>\n";
    for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
      std::snprintf(buf, sizeof buf, "     <vertex x=\"%.9g\" y=\"%.9g\" z=\"%.9g\"/>\n", mesh.V(i, 0),
                    mesh.V(i, 1), mesh.V(i, 2));
      x += buf;
    }
    x += "    </vertices>\n    <triangles>\n";
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      if (mesh.F(f, 0) == mesh.F(f, 1) || mesh.F(f, 1) == mesh.F(f, 2) || mesh.F(f, 0) == mesh.F(f, 2))
        return make_error(ErrorCode::InvalidArgument,
                          "3mf: " + who + " face " + std::to_string(f) + " repeats a vertex (3MF forbids it)");
      std::snprintf(buf, sizeof buf, "     <triangle v1=\"%d\" v2=\"%d\" v3=\"%d\"/>\n", mesh.F(f, 0),
                    mesh.F(f, 1), mesh.F(f, 2));
      x += buf;
    }
    x += "    </triangles>\n   </mesh>\n  </object>\n";
  }
  x += " </resources>\n <build>\n";
  if (items.empty())
    for (size_t m = 0; m < meshes.size(); ++m) x += "  <item objectid=\"" + std::to_string(m + 1) + "\"/>\n";
  for (const ThreemfItem& item : items) {
    // 3MF's matrix acts on row vectors: m00 m01 m02 m10 … m32 is our column-vector matrix transposed.
    const Eigen::Matrix4d& T = item.transform;
    std::string transform;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) {
        std::snprintf(buf, sizeof buf, "%s%.17g", transform.empty() ? "" : " ", T(r, c));
        transform += buf;
      }
    x += "  <item objectid=\"" + std::to_string(item.object + 1) + "\" transform=\"" + transform + "\"";
    if (item.metadata.empty()) {
      x += "/>\n";
      continue;
    }
    x += ">\n   <metadatagroup>\n";
    for (const auto& [name, value] : item.metadata)
      x += "    <metadata name=\"icomp:" + xml_escape(name) + "\">" + xml_escape(value) + "</metadata>\n";
    x += "   </metadatagroup>\n  </item>\n";
  }
  x += " </build>\n</model>\n";
  return x;
}

// A complete .3mf file in memory (for wasm downloads).
inline Expected<std::string> threemf_bytes(const std::vector<Mesh>& meshes, const std::vector<ThreemfItem>& items = {}) {
  if (meshes.empty()) return make_error(ErrorCode::InvalidArgument, "3mf: no meshes to write");
  ICOMP_TRY_ASSIGN(std::string model, threemf_model_xml(meshes, items));
  const std::string content_types =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\">\n"
      " <Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/>\n"
      " <Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/>\n"
      "</Types>\n";
  const std::string rels =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\">\n"
      " <Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" "
      "Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/>\n"
      "</Relationships>\n";
  return zip_stored({{"[Content_Types].xml", content_types}, {"_rels/.rels", rels}, {"3D/3dmodel.model", model}});
}

inline Expected<std::string> threemf_bytes(const Mesh& mesh) { return threemf_bytes(std::vector<Mesh>{mesh}); }

inline Status write_3mf(const std::string& path, const std::vector<Mesh>& meshes) {
  auto bytes = threemf_bytes(meshes);
  if (!bytes) return bytes.error().with_context(path);
  std::ofstream out(path, std::ios::binary);
  if (!out) return make_error(ErrorCode::Io, path + ": cannot open for writing");
  out.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
  if (!out) return make_error(ErrorCode::Io, path + ": write failed");
  return {};
}

inline Status write_3mf(const std::string& path, const Mesh& mesh) { return write_3mf(path, std::vector<Mesh>{mesh}); }

}  // namespace icomp
