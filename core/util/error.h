// tracevol::Error: the one exception type of the library. It carries a kind and a context
// (file path with byte offset or line, JSON pointer, option name) so that every edge (CLI,
// HTTP) can say *where* something is wrong. Depends on nothing but the standard library.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace tracevol {

enum class ErrorKind {
    InvalidArgument,  // a caller-supplied value is out of range or malformed
    Io,               // a file could not be opened, read or written
    Format,           // a file's content does not match its declared format
    LimitExceeded,    // a declared size exceeds the configured memory limit
    Unsupported,      // a valid but unsupported variant of a format or option
    Cancelled,
    Internal,
};

const char* to_string(ErrorKind kind);

class Error : public std::runtime_error {
public:
    Error(ErrorKind kind, std::string context, std::string message);

    ErrorKind kind() const { return kind_; }
    // Where: "path/to/file.vtk:byte 1234", "file.nhdr:line 7", "--tolerance", "/views/0/fov".
    const std::string& context() const { return context_; }
    const std::string& message() const { return message_; }

private:
    ErrorKind kind_;
    std::string context_;
    std::string message_;
};

// Context helpers so that every reader names places the same way.
std::string at_byte(const std::string& path, std::uint64_t offset);
std::string at_line(const std::string& path, std::uint64_t line);

}  // namespace tracevol
