// The form's sections for what is drawn and from where: the mesh, the model transform and
// the camera.  Each takes the form (its widgets, the schema, the assets) and returns a fieldset
// (or, for what a first-timer can leave alone, a collapsed section).

import { assetLabel } from "./widgets.js";

export function meshSection(f) {
  const scene = f.getScene();
  const mesh = scene.mesh || f.schema.defaultScene().mesh;
  const kind = mesh.asset ? mesh.asset : mesh.primitive;
  const primitives = f.schema.primitives();
  const options = [...primitives.map((p) => [p, p]), ["builtin:teapot", "Utah teapot"],
    ...f.assets.meshes.map((m) => [m.id, `${assetLabel(m)} (${m.faces} faces)`])];
  const pick = f.select(["mesh"], "Mesh", options, {
    current: kind, // scene.mesh is an object: the menu shows its primitive or asset id
    onPick: (v) => f.set(["mesh"], primitives.includes(v) ? f.schema.meshDefaults(v) : { asset: v }, true),
  });
  const parts = [pick];
  if (!mesh.asset) {
    const props = f.schema.pick(f.schema.json.properties.mesh, mesh).properties;
    for (const [key, p] of Object.entries(props)) {
      if (key === "primitive") continue;
      const label = { subdivisions: "Subdivisions", segments: "Segments", major_radius: "Major radius", minor_radius: "Minor radius", major_sections: "Major sections", minor_sections: "Minor sections" }[key] || key;
      parts.push(p.type === "integer" ? f.integer(["mesh", key], label) : f.number(["mesh", key], label));
    }
  }
  parts.push(f.upload(["mesh", "asset"], "Upload a mesh", ".obj,.ply,.stl,.glb", "mesh"));
  return f.section("Mesh", ...parts);
}

export function modelSection(f) {
  return f.section({ title: "Model transform (M = T·Rz·Ry·Rx·S)", advanced: true, key: "model" },
    f.vec3(["model", "translate"], "Translate"),
    f.vec3(["model", "rotate_deg"], "Rotate (degrees)"),
    f.vec3(["model", "scale"], "Scale"));
}

export function cameraSection(f) {
  return f.section("Camera (drag the image or use the arrow keys to orbit; wheel or +/− to zoom)",
    f.vec3(["camera", "eye"], "Eye"),
    f.vec3(["camera", "target"], "Target"),
    f.vec3(["camera", "up"], "Up"),
    f.number(["camera", "fov_y_deg"], "Vertical field of view (°)"),
    f.section({ title: "Near and far planes", advanced: true, key: "camera.clip" },
      f.number(["camera", "near"], "Near"),
      f.number(["camera", "far"], "Far")));
}
