// ShaderProgram: a linked GLSL program (vertex + fragment, or compute) owned RAII-style.
// Compile and link failures throw a tracevol::Error that carries the driver's info log.
// Needs the owning context current. Depends on gl_functions.h and core/util/error.h.
#pragma once

#include <initializer_list>
#include <string>
#include <string_view>

#include "core/render/gl_functions.h"

namespace tracevol {

class ShaderProgram {
public:
    // Throws Error(Internal, "shader program <name>, fragment shader", "compile failed:
    // <log>") or (..., "link failed: <log>"): the sources are the project's own, so a failure
    // is a bug or a driver without GLSL 4.50, never a user error.
    ShaderProgram(const GlFunctions& gl, std::string name, std::string_view vertex_source,
                  std::string_view fragment_source);
    static ShaderProgram compute(const GlFunctions& gl, std::string name,
                                 std::string_view compute_source);
    ~ShaderProgram();
    ShaderProgram(ShaderProgram&& other) noexcept;
    ShaderProgram& operator=(ShaderProgram&& other) noexcept;
    ShaderProgram(const ShaderProgram&) = delete;
    ShaderProgram& operator=(const ShaderProgram&) = delete;

    GLuint id() const { return program_; }
    const std::string& name() const { return name_; }
    void use() const;
    // -1 when the program has no such active uniform (the compiler may drop unused ones).
    GLint uniform_location(const char* uniform) const;

private:
    struct Stage {
        GLenum type;
        std::string_view source;
    };
    ShaderProgram(const GlFunctions& gl, std::string name, std::initializer_list<Stage> stages);
    void release() noexcept;

    const GlFunctions* gl_ = nullptr;
    std::string name_;
    GLuint program_ = 0;
};

}  // namespace tracevol
