#include "core/util/error.h"

namespace tracevol {

const char* to_string(ErrorKind kind) {
    switch (kind) {
        case ErrorKind::InvalidArgument:
            return "invalid argument";
        case ErrorKind::Io:
            return "i/o error";
        case ErrorKind::Format:
            return "format error";
        case ErrorKind::LimitExceeded:
            return "limit exceeded";
        case ErrorKind::Unsupported:
            return "unsupported";
        case ErrorKind::Cancelled:
            return "cancelled";
        case ErrorKind::Internal:
            return "internal error";
    }
    return "error";
}

static std::string compose(const std::string& context, const std::string& message) {
    return context.empty() ? message : context + ": " + message;
}

Error::Error(ErrorKind kind, std::string context, std::string message)
    : std::runtime_error(compose(context, message)),
      kind_(kind),
      context_(std::move(context)),
      message_(std::move(message)) {}

std::string at_byte(const std::string& path, std::uint64_t offset) {
    return path + ":byte " + std::to_string(offset);
}

std::string at_line(const std::string& path, std::uint64_t line) {
    return path + ":line " + std::to_string(line);
}

}  // namespace tracevol
