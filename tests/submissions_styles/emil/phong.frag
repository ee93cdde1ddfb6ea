#version 330 core
// Phong im View-Space: die Kamera liegt im Ursprung, also V = normalize(-P) – kein viewPos nötig
in vec3 posView;
in vec3 normalView;
in vec3 lightView;
out vec4 color;

void main() {
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 N = normalize(normalView);
    vec3 L = normalize(lightView - posView);
    vec3 V = normalize(-posView);
    float NdotL = dot(N, L);

    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(NdotL, 0.0) * objectColor;
    vec3 specular = vec3(0.0);
    if (NdotL > 0.0) {  // Licht von hinten? dann kein Glanzlicht
        vec3 R = reflect(-L, N);
        specular = vec3(1.0) * pow(max(dot(R, V), 0.0), 32.0);
    }
    color = vec4(ambient + diffuse + specular, 1.0);
}
