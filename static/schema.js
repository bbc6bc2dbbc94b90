// The scene's JSON Schema (GET /v1/schema), read for its enums, defaults and ranges, so that
// the playground copies none of them.

export class SceneSchema {
  constructor(json) {
    this.json = json;
    this.defs = json.$defs || {};
  }

  static async load(getJson) {
    return new SceneSchema(await getJson("/v1/schema"));
  }

  deref(node) {
    while (node && node.$ref) node = this.defs[node.$ref.split("/").pop()];
    return node;
  }

  // A node's branches: anyOf/oneOf members other than null, dereferenced, a union inside a
  // union flattened (an optional tagged union: anyOf [oneOf [...], null]).
  branches(node) {
    node = this.deref(node);
    if (!node) return [];
    const list = node.oneOf || node.anyOf;
    if (!list) return [node];
    return list.flatMap((b) => {
      const d = this.deref(b);
      if (!d || d.type === "null") return [];
      return d.oneOf || d.anyOf ? this.branches(d) : [d];
    });
  }

  // The branch of a tagged union that an object takes: by its tag (type, primitive), or the
  // first object branch.
  pick(node, value) {
    const options = this.branches(node);
    if (options.length <= 1) return options[0];
    for (const b of options) {
      const props = b.properties || {};
      for (const tag of ["type", "primitive", "form"]) {
        const t = props[tag];
        if (t && value && typeof value === "object" && value[tag] !== undefined && (t.const === value[tag] || (t.enum || []).includes(value[tag]))) return b;
      }
      if (value && typeof value === "object" && b.required && b.required.every((k) => k in value) && !(b.properties.type || b.properties.primitive)) return b;
    }
    return options.find((b) => b.type === "object" || b.properties) || options[0];
  }

  // The schema node at a JSON path of a scene (the scene decides the union branches).
  node(path, scene = {}) {
    let node = this.json, value = scene;
    for (const key of path) {
      node = this.pick(node, value);
      if (!node) return undefined;
      if (typeof key === "number") node = node.items || (node.prefixItems || [])[key];
      else node = (node.properties || {})[key];
      value = value == null ? undefined : value[key];
      if (!node) return undefined;
    }
    return node;
  }

  // The field's own schema, with the union resolved for the value it holds (or would).
  leaf(path, scene) {
    const raw = this.node(path, scene);
    if (!raw) return undefined;
    const value = path.reduce((v, k) => (v == null ? undefined : v[k]), scene);
    const picked = this.pick(raw, value) || {};
    return { ...picked, default: raw.default !== undefined ? raw.default : picked.default, description: raw.description || picked.description };
  }

  default(path, scene) {
    const n = this.leaf(path, scene);
    if (!n) return undefined;
    if (n.default !== undefined) return structuredClone(n.default);
    return undefined;
  }

  enum(path, scene) {
    const n = this.leaf(path, scene);
    return n && n.enum ? [...n.enum] : null;
  }

  range(path, scene) {
    const n = this.leaf(path, scene) || {};
    return {
      min: n.minimum ?? n.ge ?? n.exclusiveMinimum,
      max: n.maximum ?? n.le ?? n.exclusiveMaximum,
    };
  }

  // An object of a $defs model with every default its properties declare (nulls left out).
  defaults(def, extra = {}) {
    const node = this.deref(typeof def === "string" ? this.defs[def] : def) || {};
    const out = {};
    for (const [k, p] of Object.entries(node.properties || {})) {
      if (p.const !== undefined) out[k] = p.const;
      else if (p.default !== undefined && p.default !== null) out[k] = structuredClone(p.default);
    }
    return Object.assign(out, extra);
  }

  // The light types and each one's defaults, from the lights' tagged union.
  lightTypes() {
    return this.branches(this.json.properties.lights.items).map((b) => b.properties.type.const);
  }

  lightDefaults(type) {
    const branch = this.branches(this.json.properties.lights.items).find((b) => b.properties.type.const === type);
    return this.defaults(branch);
  }

  // Mesh primitives ("sphere", ...) and each one's defaults; asset meshes are not primitives.
  primitives() {
    return this.branches(this.json.properties.mesh).filter((b) => b.properties.primitive).map((b) => b.properties.primitive.const);
  }

  meshDefaults(primitive) {
    const branch = this.branches(this.json.properties.mesh).find((b) => b.properties.primitive && b.properties.primitive.const === primitive);
    return this.defaults(branch, { primitive });
  }

  // What the server owns beyond the scene's JSON Schema, in its "x-shadeplay" block: the
  // physically based models (whose unset attenuation is the inverse square and whose unset
  // colours get the server's default intensity, docs/models.md) and the conventions' defaults.
  extension() {
    const x = this.json["x-shadeplay"];
    if (!x) throw new Error("GET /v1/schema has no x-shadeplay block (the server is older than the playground)");
    return x;
  }

  physicalModels() {
    return [...this.extension().physical_models];
  }

  isPhysical(lighting) {
    return this.extension().physical_models.includes(lighting);
  }

  // The attenuation (c1, c2, c3) a physically based model gives a point or spot light that sets none.
  physicalDefaultAttenuation() {
    return { ...this.extension().physical_default_attenuation };
  }

  // The conventions a scene renders with: its own, the server's default for each it leaves out.
  conventions(scene) {
    const own = Object.entries((scene && scene.conventions) || {}).filter(([, v]) => v != null);
    return { ...this.extension().conventions, ...Object.fromEntries(own) };
  }

  // The scene a student starts from: the schema's defaults.  The schema has no default for
  // `mesh` and `lights` (the server fills them from factories): the mesh is the primitive
  // whose tag has a default, and the lights are one point light (SCENE.md's), unless the
  // schema says otherwise.
  defaultScene() {
    const props = this.json.properties;
    const scene = {};
    const mesh = props.mesh.default || (() => {
      const b = this.branches(props.mesh).find((x) => x.properties.primitive && x.properties.primitive.default !== undefined);
      return b ? this.meshDefaults(b.properties.primitive.default) : undefined;
    })();
    if (mesh) scene.mesh = mesh;
    for (const [k, p] of Object.entries(props)) {
      if (k === "mesh" || k === "quality") continue;
      if (p.default === undefined || p.default === null) continue;
      let v = structuredClone(p.default);
      if (v && typeof v === "object" && !Array.isArray(v)) v = Object.fromEntries(Object.entries(v).filter(([, x]) => x !== null));
      scene[k] = v;
    }
    if (scene.material) {
      // The GGX parameters belong to the ggx model; the form shows them there.
      for (const k of ["roughness", "metallic", "reflectance"]) delete scene.material[k];
    }
    if (!scene.lights) {
      const point = this.lightDefaults("point");
      scene.lights = [{ type: "point", position: point.position }];
    }
    const order = ["mesh", "model", "camera", "material", "lights"];
    return Object.fromEntries([...order.filter((k) => k in scene).map((k) => [k, scene[k]]), ...Object.entries(scene).filter(([k]) => !order.includes(k))]);
  }

  // The scene the playground opens with (no scene in the address) and Reset goes back to:
  // the schema's defaults with lights that teach.  The contract's default light, 173 units
  // away, leaves f_a = 1 / (c1 + c2·d + c3·d²) nowhere to show anything (any c2 > 0 blackens
  // the sphere) and its 30° spot covers the whole sphere.  So: a point light 3.5 units from
  // the sphere (c2 = 0.1 dims it to about 0.75, c2 = 1 to about 0.2) and a spot aimed at the
  // centre from 4.6 units, whose 8° cone lights a disc on the sphere's lower left, its edge in
  // view (docs/playground.md, "The starting scene").  The lights section says how this
  // differs from the service's own default.
  startingScene() {
    return { ...this.defaultScene(), lights: structuredClone(STARTING_LIGHTS) };
  }
}

export const STARTING_LIGHTS = [
  { type: "point", position: [2, 2, 2] },
  { type: "spot", position: [-2, -1, 4], direction: [2, 1, -4], cutoff_deg: 8 },
];
