#version 330 core

in vec3 v_position;
in vec3 v_normal;

uniform vec3 object_color;
uniform vec3 light_pos;
uniform vec3 light_color;
uniform vec3 camera_pos;
uniform float ambient_strength;
uniform float diffuse_strength;
uniform float specular_strength;
uniform float shininess;

out vec4 frag_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 l = normalize(light_pos - v_position);
    vec3 v = normalize(camera_pos - v_position);
    float n_dot_l = dot(n, l);

    vec3 ambient = ambient_strength * object_color;
    vec3 diffuse = diffuse_strength * max(n_dot_l, 0.0) * object_color * light_color;

    vec3 specular = vec3(0.0);
    if (n_dot_l > 0.0) {
        vec3 r = reflect(-l, v_normal);
        specular = specular_strength * pow(max(dot(r, v), 0.0), shininess) * light_color;
    }

    frag_color = vec4(ambient + diffuse + specular, 1.0);
}
