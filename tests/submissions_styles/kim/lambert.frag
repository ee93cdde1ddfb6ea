#version 330 core

in vec3 v_position;
in vec3 v_normal;

uniform vec3 object_color;
uniform vec3 light_pos;
uniform vec3 light_color;
uniform float ambient_strength;
uniform float diffuse_strength;

out vec4 frag_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 l = normalize(light_pos - v_position);
    vec3 ambient = ambient_strength * object_color;
    vec3 diffuse = diffuse_strength * max(dot(n, l), 0.0) * object_color * light_color;
    frag_color = vec4(ambient + diffuse, 1.0);
}
