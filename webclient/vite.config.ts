/// <reference types="vitest/config" />
// Vite build of the crowd editor. FastAPI serves webclient/dist at /editor/ (PLAN.md "Page"), so
// every asset URL is built under that base. `npm run dev` proxies the API to a local server.
import { defineConfig } from "vite";

export default defineConfig({
  base: "/editor/",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    sourcemap: true,
    chunkSizeWarningLimit: 1200,
  },
  server: {
    proxy: {
      "/api": "http://127.0.0.1:8000",
      "/start": "http://127.0.0.1:8000",
    },
  },
  test: {
    include: ["src/**/*.test.ts"],
    environment: "node",
  },
});
