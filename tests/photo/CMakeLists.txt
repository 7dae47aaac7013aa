# tests for ave_photo
