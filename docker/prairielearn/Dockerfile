# syntax=docker/dockerfile:1
# PrairieLearn's external grader: the shadeplay image (docker/Dockerfile) with the grading
# entrypoint.  Build the first from the repository root and this one from this folder (its
# own build context: the root's .dockerignore lets in only what docker/Dockerfile copies),
# then push it where PrairieLearn pulls from (Docker Hub) and sync it (README.md here):
#   docker build -f docker/Dockerfile -t shadeplay .
#   docker build --build-arg SHADEPLAY_IMAGE=shadeplay -t YOU/shadeplay-prairielearn:2026a docker/prairielearn
# tests/robustness/test_image.py builds it on the image it has just built, and runs it in
# PrairieLearn's layout with the network off.
ARG SHADEPLAY_IMAGE=shadeplay
FROM ${SHADEPLAY_IMAGE}

# PrairieLearn's job folder (/grade) belongs to root, mode 0700: the entrypoint starts as
# root, copies the inputs out and grades as the shadeplay user (uid 10001).
# hadolint ignore=DL3002
USER 0
COPY grade.sh /usr/local/bin/shadeplay-grade
RUN chmod 755 /usr/local/bin/shadeplay-grade

# Not a service here: no port, no health check; a grading job runs the entrypoint and ends.
HEALTHCHECK NONE
ENTRYPOINT ["/usr/local/bin/shadeplay-grade"]
CMD []
