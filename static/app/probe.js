// What the browser tests and the benchmark read of the page: window.__playground.

export const pg = (window.__playground = { applied: 0, lastScene: null, ready: false });
