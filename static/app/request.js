// What is sent: the scene with its optional blocks left empty dropped (not sent half-filled),
// the student's shader when it is in use, and the preview's reduced size.

// The dialects, if the schema has them (shader.dialect): the picker appears only then.
export function dialectsOf(schema) {
  const node = schema.defs.Shader && schema.defs.Shader.properties && schema.defs.Shader.properties.dialect;
  if (!node) return null;
  const n = schema.branches(node).find((b) => b.enum) || node;
  return n.enum ? { list: n.enum, default: node.default ?? n.default ?? n.enum[0] } : null;
}

export function requests(schema, state, dialects) {
  // The student's shader (the stages with text, the dialect when not the default), or null.
  function studentShader() {
    const shader = {};
    for (const stage of ["fragment", "vertex"]) if (state.shader[stage].trim()) shader[stage] = state.shader[stage];
    if (!Object.keys(shader).length) return null;
    if (state.shader.dialect && dialects && state.shader.dialect !== dialects.default) shader.dialect = state.shader.dialect;
    return shader;
  }

  function cleaned(s, quality = "full") {
    const out = structuredClone(s);
    if (out.cel) {
      if (out.cel.bands === "" || out.cel.bands == null) delete out.cel.bands;
      if (out.cel.outline && !(out.cel.outline.width_px > 0)) delete out.cel.outline;
    }
    if (out.environment && out.environment.reflect && !(out.environment.reflect.strength > 0)) delete out.environment.reflect;
    const shader = studentShader();
    if (shader && state.shader.use) out.shader = shader;
    else delete out.shader;
    if (quality !== "full") {
      // The preview: a fraction of the pixels (same aspect), no MSAA, no supersampling.
      const w = out.width ?? schema.default(["width"]), h = out.height ?? schema.default(["height"]);
      out.width = Math.max(1, Math.round(w * quality.scale));
      out.height = Math.max(1, Math.round(h * quality.scale));
      out.msaa = 0;
      if (out.quality && out.quality.supersample > 1) out.quality = { ...out.quality, supersample: 1 };
    }
    return out;
  }

  return { studentShader, cleaned };
}
