#version 450 core
// The drawable hull (core/trace/drawable_hull.h): faces in the raycaster's frame.
layout(location = 0) in vec3 a_position;
uniform mat4 u_view_proj;
out vec3 v_position;

void main() {
    v_position = a_position;
    gl_Position = u_view_proj * vec4(a_position, 1.0);
}
