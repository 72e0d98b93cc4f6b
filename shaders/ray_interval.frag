#version 450 core
// Each pixel's ray from the eye through the drawable hull: the ray parameter t of every face it
// crosses (t = |p - eye|, the parameter of raycast.frag's rays), blended with MIN into red and
// MAX into alpha, gives the span outside which no sample of that ray can be drawn.
uniform vec3 u_eye;
in vec3 v_position;
out vec4 o_t;

void main() {
    float t = length(v_position - u_eye);
    o_t = vec4(t, 0.0, 0.0, t);
}
