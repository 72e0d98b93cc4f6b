#include "core/io/vti_writer.h"

#include <algorithm>
#include <cstdio>
#include <ostream>
#include <utility>

#include "core/io/atomic_file.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

std::size_t element_bytes(VtiType t) { return t == VtiType::UInt8 ? 1 : 4; }

const char* type_name(VtiType t) {
    switch (t) {
        case VtiType::Float32:
            return "Float32";
        case VtiType::Int32:
            return "Int32";
        case VtiType::UInt8:
            return "UInt8";
    }
    return "?";
}

std::string xml_escaped(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

void put_u64_le(std::ostream& out, std::uint64_t v) {
    char b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<char>((v >> (8 * i)) & 0xff);
    out.write(b, 8);
}

// `size` bytes of elements of `e` bytes in little-endian order, whatever the host's.
void put_le(std::ostream& out, const char* p, std::size_t size, std::size_t e) {
    if (e == 1 || host_is_little_endian()) {
        out.write(p, static_cast<std::streamsize>(size));
        return;
    }
    std::vector<char> swapped(size);
    for (std::size_t i = 0; i < swapped.size(); i += e) {
        for (std::size_t b = 0; b < e; ++b) swapped[i + b] = p[i + e - 1 - b];
    }
    out.write(swapped.data(), static_cast<std::streamsize>(swapped.size()));
}

void put_array_le(std::ostream& out, const VtiArray& a) {
    const std::size_t e = element_bytes(a.type);
    if (!a.generate) {
        put_le(out, reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size(), e);
        return;
    }
    // A chunk of 4 MiB keeps the buffer small and each generate call worth parallelising.
    constexpr std::size_t kChunkBytes = std::size_t(4) << 20;
    const std::size_t chunk = kChunkBytes / e / std::size_t(a.components) * a.components;
    std::vector<std::byte> buffer(std::min(chunk, a.generated_values) * e);
    for (std::size_t begin = 0; begin < a.generated_values; begin += chunk) {
        const std::size_t end = std::min(a.generated_values, begin + chunk);
        a.generate(begin, end, buffer.data());
        put_le(out, reinterpret_cast<const char*>(buffer.data()), (end - begin) * e, e);
    }
}

}  // namespace

std::size_t VtiArray::byte_size() const {
    return generate ? generated_values * element_bytes(type) : bytes.size();
}

VtiArray VtiArray::generated(std::string name, VtiType type, int components, std::size_t values,
                             Generate generate) {
    VtiArray a{std::move(name), type, components, {}, values, std::move(generate)};
    return a;
}

VtiArray VtiArray::of(std::string name, std::span<const float> values, int components) {
    return {std::move(name), VtiType::Float32, components, std::as_bytes(values), 0, {}};
}
VtiArray VtiArray::of(std::string name, std::span<const std::int32_t> values, int components) {
    return {std::move(name), VtiType::Int32, components, std::as_bytes(values), 0, {}};
}
VtiArray VtiArray::of(std::string name, std::span<const std::uint8_t> values, int components) {
    return {std::move(name), VtiType::UInt8, components, std::as_bytes(values), 0, {}};
}

void write_vti(const std::string& path, const VtiImage& image) {
    const Dims& d = image.dims;
    if (d.x < 1 || d.y < 1 || d.z < 1) {
        throw Error(ErrorKind::InvalidArgument, path, "image dimensions must be positive");
    }
    for (const VtiArray& a : image.arrays) {
        if (a.name.empty()) throw Error(ErrorKind::InvalidArgument, path, "unnamed array");
        for (char c : a.name) {
            if (static_cast<unsigned char>(c) < 0x20) {
                throw Error(ErrorKind::InvalidArgument, a.name, "control character in name");
            }
        }
        if (a.components < 1) {
            throw Error(ErrorKind::InvalidArgument, a.name, "components must be at least 1");
        }
        const std::size_t want = d.count() * std::size_t(a.components) * element_bytes(a.type);
        if (a.byte_size() != want) {
            throw Error(ErrorKind::InvalidArgument, a.name,
                        "holds " + std::to_string(a.byte_size()) + " bytes, the image needs " +
                            std::to_string(want));
        }
    }

    const std::string extent = "0 " + std::to_string(d.x - 1) + " 0 " + std::to_string(d.y - 1) +
                               " 0 " + std::to_string(d.z - 1);
    std::string xml;
    xml += "<?xml version=\"1.0\"?>\n";
    xml +=
        "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
        "header_type=\"UInt64\">\n";
    xml += "  <ImageData WholeExtent=\"" + extent + "\" Origin=\"" + number(image.origin.x) + " " +
           number(image.origin.y) + " " + number(image.origin.z) + "\" Spacing=\"" +
           number(image.spacing.x) + " " + number(image.spacing.y) + " " + number(image.spacing.z) +
           "\" Direction=\"1 0 0 0 1 0 0 0 1\">\n";
    xml += "    <Piece Extent=\"" + extent + "\">\n";
    xml += "      <PointData";
    if (!image.active_scalars.empty()) {
        xml += " Scalars=\"" + xml_escaped(image.active_scalars) + "\"";
    }
    if (!image.active_vectors.empty()) {
        xml += " Vectors=\"" + xml_escaped(image.active_vectors) + "\"";
    }
    xml += ">\n";
    std::uint64_t offset = 0;  // from the byte after '_'; each block is a UInt64 size + data
    for (const VtiArray& a : image.arrays) {
        xml += "        <DataArray type=\"" + std::string(type_name(a.type)) + "\" Name=\"" +
               xml_escaped(a.name) + "\"";
        if (a.components != 1) {
            xml += " NumberOfComponents=\"" + std::to_string(a.components) + "\"";
        }
        xml += " format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
        offset += 8 + a.byte_size();
    }
    xml += "      </PointData>\n";
    xml += "      <CellData>\n      </CellData>\n";
    xml += "    </Piece>\n";
    xml += "  </ImageData>\n";
    xml += "  <AppendedData encoding=\"raw\">\n   _";

    write_file_atomically(path, [&](std::ostream& out) {
        out.write(xml.data(), static_cast<std::streamsize>(xml.size()));
        for (const VtiArray& a : image.arrays) {
            put_u64_le(out, a.byte_size());
            put_array_le(out, a);
        }
        out << "\n  </AppendedData>\n</VTKFile>\n";
    });
}

}  // namespace tracevol
