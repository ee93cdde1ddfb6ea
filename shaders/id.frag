#version 330 core
// Object-id pass: paired with each material's own vertex shader (so the silhouette comes
// from exactly the projection that shader applies) and drawn without anti-aliasing into a
// one-channel float target. 0 is the background; object k writes k + 1 (exact below 2^24).

uniform float objectId;

out vec4 fragId;

void main() {
    fragId = vec4(objectId, 0.0, 0.0, 1.0);
}
