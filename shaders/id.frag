#version 330 core
// Object-id pass: paired with each material's own vertex shader (so the silhouette comes
// from exactly the projection that shader applies) and drawn without anti-aliasing into a
// 16-bit unsigned integer target. 0 is the background; object k writes k + 1 (a scene has
// at most 10 000 nodes, so every id fits).

uniform uint objectId;

out uint fragId;

void main() {
    fragId = objectId;
}
