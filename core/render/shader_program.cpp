#include "core/render/shader_program.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "core/util/error.h"

namespace tracevol {

namespace {

const char* stage_name(GLenum type) {
    switch (type) {
        case GL_VERTEX_SHADER:
            return "vertex";
        case GL_FRAGMENT_SHADER:
            return "fragment";
        case GL_COMPUTE_SHADER:
            return "compute";
    }
    return "other";
}

std::string shader_log(const GlFunctions& gl, GLuint shader) {
    GLint length = 0;
    gl.glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::string log(std::size_t(std::max(length, 1)), '\0');
    gl.glGetShaderInfoLog(shader, GLsizei(log.size()), nullptr, log.data());
    log.resize(log.find('\0') == std::string::npos ? log.size() : log.find('\0'));
    return log.empty() ? "(the driver gave no log)" : log;
}

std::string program_log(const GlFunctions& gl, GLuint program) {
    GLint length = 0;
    gl.glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    std::string log(std::size_t(std::max(length, 1)), '\0');
    gl.glGetProgramInfoLog(program, GLsizei(log.size()), nullptr, log.data());
    log.resize(log.find('\0') == std::string::npos ? log.size() : log.find('\0'));
    return log.empty() ? "(the driver gave no log)" : log;
}

}  // namespace

ShaderProgram::ShaderProgram(const GlFunctions& gl, std::string name,
                             std::string_view vertex_source, std::string_view fragment_source)
    : ShaderProgram(gl, std::move(name),
                    {{GL_VERTEX_SHADER, vertex_source}, {GL_FRAGMENT_SHADER, fragment_source}}) {}

ShaderProgram ShaderProgram::compute(const GlFunctions& gl, std::string name,
                                     std::string_view compute_source) {
    return ShaderProgram(gl, std::move(name), {{GL_COMPUTE_SHADER, compute_source}});
}

ShaderProgram::ShaderProgram(const GlFunctions& gl, std::string name,
                             std::initializer_list<Stage> stages)
    : gl_(&gl), name_(std::move(name)) {
    const std::string where = "shader program " + name_;
    std::vector<GLuint> shaders;
    auto delete_shaders = [&] {
        for (GLuint s : shaders) gl.glDeleteShader(s);
    };
    for (const Stage& stage : stages) {
        const GLuint s = gl.glCreateShader(stage.type);
        if (s == 0) {
            delete_shaders();
            throw Error(ErrorKind::Internal, where,
                        std::string("glCreateShader(") + stage_name(stage.type) + ") failed");
        }
        shaders.push_back(s);
        const GLchar* text = stage.source.data();
        const GLint length = GLint(stage.source.size());
        gl.glShaderSource(s, 1, &text, &length);
        gl.glCompileShader(s);
        GLint ok = GL_FALSE;
        gl.glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
        if (ok != GL_TRUE) {
            const std::string log = shader_log(gl, s);
            delete_shaders();
            throw Error(ErrorKind::Internal, where + ", " + stage_name(stage.type) + " shader",
                        "compile failed:\n" + log);
        }
    }
    program_ = gl.glCreateProgram();
    for (GLuint s : shaders) gl.glAttachShader(program_, s);
    gl.glLinkProgram(program_);
    // Shaders are only needed until the link; deleting them now leaves no orphans on error.
    for (GLuint s : shaders) gl.glDetachShader(program_, s);
    delete_shaders();
    GLint ok = GL_FALSE;
    gl.glGetProgramiv(program_, GL_LINK_STATUS, &ok);
    if (ok != GL_TRUE) {
        const std::string log = program_log(gl, program_);
        release();
        throw Error(ErrorKind::Internal, where, "link failed:\n" + log);
    }
    check_gl_error(gl, where);
}

ShaderProgram::~ShaderProgram() { release(); }

ShaderProgram::ShaderProgram(ShaderProgram&& other) noexcept
    : gl_(other.gl_), name_(std::move(other.name_)), program_(std::exchange(other.program_, 0)) {}

ShaderProgram& ShaderProgram::operator=(ShaderProgram&& other) noexcept {
    if (this != &other) {
        release();
        gl_ = other.gl_;
        name_ = std::move(other.name_);
        program_ = std::exchange(other.program_, 0);
    }
    return *this;
}

void ShaderProgram::release() noexcept {
    if (gl_ != nullptr && program_ != 0) gl_->glDeleteProgram(program_);
    program_ = 0;
}

void ShaderProgram::use() const { gl_->glUseProgram(program_); }

GLint ShaderProgram::uniform_location(const char* uniform) const {
    return gl_->glGetUniformLocation(program_, uniform);
}

}  // namespace tracevol
